// SPDX-License-Identifier: MIT
// prodeb — nn::LeafLayer<Derived, T>: the boilerplate of a layer without inner layers,
// written once (CRTP). A leaf declares its parameter tensors in `parameter_table()` and
// implements forward and backward; the base derives the rest of the contract (layer.hpp):
//
//   Cache = NoCache, forward_train = forward, for_each_parameter (visits the table and marks
//   derived state stale), zero_grad (clears the table's gradients), prepare (nothing to do
//   unless the leaf keeps derived state; then it defines prepare() and mark_stale()).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/nn/context.hpp"
#include "prodeb/nn/layer.hpp"

#include <algorithm>
#include <array>

PRODEB_BEGIN_NAMESPACE
namespace nn {

template <class Derived, class T>
class LeafLayer {
public:
    using scalar = T;
    using Cache = NoCache;

    template <std::size_t CI, std::size_t CO>
    void forward_train(ConstView<CI, T> x, TensorView<CO, T> y, Cache&, Context<T>& ctx) {
        self().forward(x, y, ctx);
    }
    template <class F>
    void for_each_parameter(F&& f) {
        self().mark_stale();
        for (auto& p : self().parameter_table()) f(p);
    }
    void zero_grad() {
        for (auto& p : self().parameter_table()) std::fill(p.grads.begin(), p.grads.end(), T(0));
    }
    void prepare() {}
    void mark_stale() {}
    /// A leaf without parameters has an empty table.
    std::array<ParameterRef<T>, 0> parameter_table() { return {}; }

private:
    Derived& self() { return static_cast<Derived&>(*this); }
};

}  // namespace nn
PRODEB_END_NAMESPACE
