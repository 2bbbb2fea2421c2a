// SPDX-License-Identifier: MIT
// prodeb CLI — the value range of the images a command reads as light intensities (targets,
// projector images, observations, projections).
//
// prodeb works on intensities in [0, 1]. An 8/16-bit file always is; a PFM can hold anything, and a
// PFM of values such as 1e38 or -5 is some other quantity (or a broken file): compensating it gives
// a P that means nothing. So:
//   - a value outside [-1, 2] is refused (std::runtime_error naming the file, the range found and
//     how many values are outside [0, 1]);
//   - a picture (a target, a projector image) with values outside [0, 1] but within [-1, 2] is used
//     as given, with a warning that says so;
//   - a capture (an observation R = F(T) + n, a projection F(P)) may leave [0, 1] a little by
//     itself (noise; at a depth edge the in-focus side also receives its neighbours' light, up to
//     about 1.5), so within [-1, 2] it is used without a word.
#pragma once

#include "command.hpp"

#include <prodeb/io/image_io.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace prodeb_cli {

/// What an image read is: a picture (target, projector image) or a capture (observation, projection).
enum class IntensityKind { picture, capture };

/// The widest range of values accepted as intensities (see the header comment).
inline constexpr float intensity_floor = -1.0f, intensity_ceiling = 2.0f;

/// Checks the values of `image` (its colour planes, or plane 0 of a grey one) as described above;
/// `what` names it in messages, e.g. "the target 't.pfm'".
inline void check_intensities(const prodeb::ImagePlanes& image, IntensityKind kind, const std::string& what) {
    std::size_t outside = 0, values = 0;
    float lo = image.rgb[0][0], hi = lo;
    for (std::size_t k = 0; k < (image.colour ? 3u : 1u); ++k) {
        const prodeb::Image& plane = image.rgb[k];
        for (std::size_t i = 0; i < plane.size(); ++i) {
            const float v = plane[i];
            lo = std::min(lo, v);
            hi = std::max(hi, v);
            outside += v < 0.0f || v > 1.0f;
        }
        values += plane.size();
    }
    if (outside == 0) return;
    char range[160];
    std::snprintf(range, sizeof range, "%zu of %zu values outside [0, 1] (min %g, max %g)", outside, values, static_cast<double>(lo),
                  static_cast<double>(hi));
    if (lo < intensity_floor || hi > intensity_ceiling)
        throw std::runtime_error(what + " has " + range + ": prodeb works on light intensities in [0, 1], and a value outside [" +
                                 std::to_string(static_cast<int>(intensity_floor)) + ", " + std::to_string(static_cast<int>(intensity_ceiling)) +
                                 "] is none (rescale the image to [0, 1])");
    if (kind == IntensityKind::picture) warn(what + " has " + range + ": used as given");
}

}  // namespace prodeb_cli
