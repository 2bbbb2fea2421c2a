// SPDX-License-Identifier: MIT
// Banded inference (nn/bands.hpp): band views of rows, and a network run band by band giving
// bit for bit what it gives on the whole image — for every band height on awkward sizes (tiny,
// odd multiples of the pooling factor, one band, many bands, band edges at every offset), for
// each convolution algorithm, and through an injection whose input is not adjacent in memory.
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "tensor_test_helpers.hpp"

#include <vector>

namespace test_bands {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::nn;
using test_helpers::randomise;

namespace {

template <class Net>
Tensor<Net::out_channels> run(const Net& net, const Tensor<Net::in_channels>& x, std::size_t band_rows) {
    Tensor<Net::out_channels> y(Net::out_extent(x.extent()));
    Context<float> ctx;
    ctx.band_rows = band_rows;
    net.forward(x.cview(), y.view(), ctx);
    return y;
}

/// Every band height from 1 to the height (and 0: whole image) gives the whole image's output.
template <class Net>
void check_every_band(const Net& net, Extent e, std::uint64_t seed) {
    CAPTURE(e.h);
    CAPTURE(e.w);
    Tensor<Net::in_channels> x(e);
    randomise(x, seed);
    const auto whole = run(net, x, 0);
    for (std::size_t b = 1; b <= e.h; ++b) {
        CAPTURE(b);
        const auto banded = run(net, x, b);
        CHECK(max_abs_diff(whole.cview(), banded.cview()) == 0.0);
    }
}

template <std::size_t I, std::size_t O>
using conv3 = Typed<Conv3x3, I, O, act::ReLU>;

}  // namespace

TEST_CASE("TensorView::rows: a band of rows whose halo rows are its neighbours") {
    Tensor<3> t(Extent{6, 5});
    randomise(t, 1);
    const auto band = t.view().rows(2, 3);
    CHECK(band.extent() == Extent{3, 5});
    for (std::size_t c = 0; c < 3; ++c)
        for (std::ptrdiff_t y = -1; y <= 3; ++y) CHECK(band.row(c, y) == t.view().row(c, y + 2));
    // Channel views and concatenation keep the whole tensor's strides.
    const auto tail = band.channels_view<1, 2>();
    CHECK(tail.row(0, 0) == t.view().row(1, 2));
    const auto joined = concat_views<1, 2, float>(band.channels_view<0, 1>(), tail);
    REQUIRE(joined.has_value());
    CHECK(joined->row(2, -1) == t.view().row(2, 1));
}

TEST_CASE("ProDebNet in bands: bit for bit the whole image's output, for every band height") {
    prodebnet::ProDebNet<8> net;
    he_initialise(net, 11);
    net.prepare();
    // Up to 132 rows: windows that slide many times for small bands, never for large ones.
    for (Extent e : {Extent{4, 4}, Extent{8, 12}, Extent{36, 40}, Extent{44, 20}, Extent{132, 12}}) check_every_band(net, e, 100 + e.h);
    // Wider, with every convolution algorithm (the Winograd tiles and the 2-D groups are the ones
    // band edges must respect).
    prodebnet::ProDebNet<16> wide;
    he_initialise(wide, 12);
    for (Conv3x3Algorithm a : {Conv3x3Algorithm::direct, Conv3x3Algorithm::winograd, Conv3x3Algorithm::winograd_2d}) {
        CAPTURE(int(a));
        set_conv3x3_algorithm(a);
        wide.prepare();
        check_every_band(wide, Extent{28, 72}, 7);
    }
    set_conv3x3_algorithm(Conv3x3Algorithm::automatic);
    wide.prepare();
    Tensor<2> x(Extent{100, 132});
    randomise(x, 3);
    const auto whole = run(wide, x, 0);
    for (std::size_t b : {5, 16, 33, 64, 99}) {
        CAPTURE(b);
        CHECK(max_abs_diff(whole.cview(), run(wide, x, b).cview()) == 0.0);
    }
}

TEST_CASE("Banded inference holds windows of rows: its memory does not grow with the height") {
    prodebnet::ProDebNet<8> net;
    he_initialise(net, 13);
    net.prepare();
    auto peak_of = [&](std::size_t height, std::size_t band_rows) {
        Tensor<2> x(Extent{height, 32});
        randomise(x, 4);
        Tensor<1> y(x.extent());
        memory::reset_peak();
        const std::size_t before = memory::current_bytes();
        Context<float> ctx;
        ctx.band_rows = band_rows;
        net.forward(x.cview(), y.view(), ctx);
        return memory::peak_bytes() - before;
    };
    const std::size_t short_banded = peak_of(512, 16), tall_banded = peak_of(2048, 16), tall_whole = peak_of(2048, 0);
    CAPTURE(short_banded);
    CAPTURE(tall_banded);
    CAPTURE(tall_whole);
    CHECK(tall_banded <= short_banded + short_banded / 10);
    CHECK(3 * tall_banded < tall_whole);
}

TEST_CASE("Banded int8 inference: bit for bit with static scales, close with per-call scales") {
    if (!kernels::int8_supported()) return;  // int8 itself is refused there (test_nn_int8.cpp)
    prodebnet::ProDebNet<8> net;
    he_initialise(net, 14);
    net.prepare();
    Tensor<2> x(Extent{68, 40});
    randomise(x, 9, 0.0, 1.0);
    Int8Recorder recorder;
    {
        Context<float> ctx;
        ctx.int8_recorder = &recorder;
        Tensor<1> y(x.extent());
        net.forward(x.cview(), y.view(), ctx);
    }
    const Int8Plan plan(net, recorder.table(net));
    net.prepare();
    auto run8 = [&](std::size_t band_rows, const Int8Plan* p) {
        Tensor<1> y(x.extent());
        Context<float> ctx;
        ctx.precision = Precision::int8;
        ctx.int8_plan = p;
        ctx.band_rows = band_rows;
        net.forward(x.cview(), y.view(), ctx);
        return y;
    };
    const auto fp32 = run(net, x, 0);
    const auto whole = run8(0, &plan), whole_per_call = run8(0, nullptr);
    for (std::size_t b : {1, 4, 7, 16, 33}) {
        CAPTURE(b);
        CHECK(max_abs_diff(whole.cview(), run8(b, &plan).cview()) == 0.0);
        // Per-call scales are measured per band: as close to fp32 as the whole image's int8.
        const auto banded = run8(b, nullptr);
        CHECK(max_abs_diff(banded.cview(), fp32.cview()) <= 2 * max_abs_diff(whole_per_call.cview(), fp32.cview()) + 1e-3);
    }
}

TEST_CASE("Banded inference: an injection whose input streams are not adjacent copies them band by band") {
    // The skip level's body starts with an injection, so it reads the kept maps, which lie in
    // the back slices of the skip's output on each stream: main and sub are apart.
    using Net = TwoStream<1, 1, float, Inject<conv3<2, 4>, conv3<1, 4>>,
                          Skip<Inject<conv3<8, 4>, conv3<4, 4>>, Inject<conv3<8, 3>, conv3<4, 3>>, Inject<conv3<6, 4>, conv3<3, 4>>>,
                          Heads<Typed<Conv3x3, 16, 1, act::Sigmoid>>>;
    Net net;
    he_initialise(net, 5);
    check_every_band(net, Extent{13, 9}, 21);
}

}  // namespace test_bands
