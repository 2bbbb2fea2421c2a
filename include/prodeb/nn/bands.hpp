// SPDX-License-Identifier: MIT
// prodeb — banded inference: a network's output computed in bands of rows, each layer running
// only as far down as the next band needs, so that every map between two layers need only hold a
// window of rows (BandWindow): the memory follows the image's width and the network's receptive
// field, not the height.
//
// A layer run on a band of rows of its input and output — TensorView::rows, whose rows −1 and
// n are the rows next to the band — computes exactly what it computes for those rows on the
// whole image, provided the band starts and ends where the layer's kernels start a block of
// rows: Winograd tiles (4 rows) for a 3×3 convolution, output row pairs for an up-convolution.
// So banded execution is bit-identical to whole-image execution; only int8 with per-call
// activation scales differs (it measures the scales per band).
//
// A row-banded leaf layer says how its output rows map to its input rows:
//   band_quantum           output bands start and end on multiples of it (or at the bottom);
//   band_input(from, to)   the input rows whose band produces output rows [from, to);
//   band_halo              rows below that band the layer also reads (its neighbours).
// Stream layers (Inject, Pool, Skip, Chain) derive from their parts:
//   band_quantum, band_needed(to, in)  the input rows that must be final before output rows
//                                      [·, to) can be computed,
//   band_write_end(to, in), band_written(done, state)  how far down the layer writes its output
//                                      for output rows [·, to), and has written (a skip level
//                                      writes its kept maps ahead of its body's rows),
//   band_lowest_needed(from, state)    the first input row its next band reads,
//   band_output_lowest_needed(from, state)  the first output row it reads back itself,
//   BandState, advance(x, in, y, from, to, state, ctx)  computes output rows [from, to) (in: x's
//                                      extent, which a dry run without maps still knows).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/tensor.hpp"

#include <algorithm>
#include <concepts>
#include <cstddef>
#include <numeric>
#include <stdexcept>

PRODEB_BEGIN_NAMESPACE
namespace nn {

/// Rows [begin, end).
struct RowRange {
    std::size_t begin = 0, end = 0;
};

/// A leaf layer that can run on a band of rows.
template <class L>
concept RowBanded = requires(std::size_t r) {
    { L::band_quantum } -> std::convertible_to<std::size_t>;
    { L::band_halo } -> std::convertible_to<std::size_t>;
    { L::band_input(r, r) } -> std::same_as<RowRange>;
};

/// A map between two layers of a banded pass, held as a window of its rows: image rows
/// [base, base + capacity) (and the rows above and below as the window's halo rows). A dry run
/// of the pass measures the most rows a write needs held at once (from the lowest row still to
/// be read to the end of the write); the window holds twice that, and slides down (moving the
/// rows still to be read to its top) only when a write would run past its end.
struct BandWindow {
    std::size_t height = 0, capacity = 0, base = 0, needed = 0;
    std::ptrdiff_t moved_from = 0;  // the last slide: first window row moved to row −1, and how many
    std::size_t moved_rows = 0;

    void measure(std::size_t lo, std::size_t write_end) { needed = std::max(needed, write_end - std::min(lo, write_end)); }
    void bind(std::size_t h) {
        height = h;
        capacity = std::min(h, std::max<std::size_t>(1, 2 * needed));
        base = 0;
    }
    /// Makes room for writing up to row write_end with rows [lo, written) still to be read:
    /// true when the window moved (then moved_from and moved_rows say which rows move).
    bool slide(std::size_t lo, std::size_t written, std::size_t write_end) {
        if (write_end <= base + capacity) return false;
        if (lo <= base || write_end - lo > capacity) throw std::logic_error("prodeb: banded inference: a window is too small");
        moved_from = static_cast<std::ptrdiff_t>(lo - 1 - base);
        moved_rows = written + 1 > lo ? written + 1 - lo : 0;  // image rows lo − 1 … written − 1
        base = lo;
        return true;
    }
};

/// `to` rounded up to a multiple of q, but not past the last row.
constexpr std::size_t band_align(std::size_t to, std::size_t q, std::size_t height) {
    return std::min(height, (to + q - 1) / q * q);
}

/// Input rows a row-banded leaf needs final before producing output rows [·, to).
template <RowBanded L>
constexpr std::size_t leaf_band_needed(std::size_t to, Extent in) {
    return std::min(in.h, L::band_input(0, to).end + L::band_halo);
}

/// Runs a row-banded leaf on output rows [from, to).
template <RowBanded L, std::size_t CI, std::size_t CO, class T, class Ctx>
void leaf_advance(const L& layer, const TensorView<CI, const T>& x, const TensorView<CO, T>& y, std::size_t from, std::size_t to,
                  Ctx& ctx) {
    if (from >= to) return;
    const RowRange in = L::band_input(from, to);
    layer.forward(x.rows(in.begin, in.end - in.begin), y.rows(from, to - from), ctx);
}

}  // namespace nn
PRODEB_END_NAMESPACE
