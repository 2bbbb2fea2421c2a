// SPDX-License-Identifier: MIT
// prodeb — OpenCV interop (optional): cv::Mat ⇄ prodeb images.
//
// Not part of prodeb.hpp nor of the single headers: include it where OpenCV is available
// (opencv2/core.hpp, link opencv_core). Two kinds of function:
//   - views, no copy: mat_view(img) is a cv::Mat header over a prodeb image's pixels (CV_32FC1 for
//     Image, CV_8UC1 / CV_16UC1 for BasicImage<uint8_t> / <uint16_t>); bgr_plane_views(rgb) gives
//     the three planes in OpenCV's B, G, R order, ready for cv::merge. Writes through a view change
//     the image; a view must not outlive it.
//   - conversions, one pass: image_from_mat / rgb_from_mat / planes_from_mat read a Mat (CV_8U,
//     CV_16U or CV_32F; 1, 3 (BGR) or 4 (BGRA, alpha ignored) channels; any row step, e.g. an ROI)
//     through a zero-copy view of its samples, exactly as io/image_io.hpp reads a file: integer
//     samples scaled to [0,1] (1/255, 1/65535), float samples as they are (NaN/Inf is an error),
//     colour to Rec. 601 luma for grey images. mat_from_image / mat_from_rgb write 8-bit, 16-bit
//     or float Mats (BGR) the way the image writers do: values outside [0,1] are an error for
//     integer depths unless WriteOptions::clamp asks to clamp them; rounding to nearest.
// A prodeb image is planar and float: a 3-channel or 8-bit Mat cannot be one without a copy.
#pragma once

#include "prodeb/colour/rgb_image.hpp"
#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/io/image_io.hpp"
#include "prodeb/io/raster.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <climits>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>

PRODEB_BEGIN_NAMESPACE
namespace opencv {
namespace opencv_detail {

/// OpenCV's depth code for a prodeb image's sample type.
template <class T>
constexpr int depth_of() {
    if constexpr (std::is_same_v<T, float>) return CV_32F;
    else if constexpr (std::is_same_v<T, std::uint16_t>) return CV_16U;
    else {
        static_assert(std::is_same_v<T, std::uint8_t>, "prodeb::opencv: images of float, std::uint8_t or std::uint16_t only");
        return CV_8U;
    }
}

inline std::string depth_name(int depth) {
    switch (depth) {
        case CV_8U: return "CV_8U";
        case CV_8S: return "CV_8S";
        case CV_16U: return "CV_16U";
        case CV_16S: return "CV_16S";
        case CV_32S: return "CV_32S";
        case CV_32F: return "CV_32F";
        case CV_64F: return "CV_64F";
        default: return "depth " + std::to_string(depth);
    }
}

/// std::invalid_argument "prodeb: 'NAME': WHY" (the format of the image readers' errors).
[[noreturn]] inline void refuse(const std::string& name, const std::string& why) {
    throw std::invalid_argument(std::string("prodeb: '") + name + "': " + why);
}

/// A size as OpenCV's int; std::length_error beyond INT_MAX (prodeb images may be larger).
inline int mat_size(std::size_t n, const std::string& name) {
    if (n > static_cast<std::size_t>(INT_MAX))
        throw std::length_error(std::string("prodeb: '") + name + "': " + std::to_string(n) + " rows or columns do not fit a cv::Mat");
    return static_cast<int>(n);
}

/// The Mat's samples seen as a decoded file (no copy): its data pointer, row step and sample type.
inline io_detail::Raster raster_view(const cv::Mat& m, const std::string& name) {
    if (m.empty()) refuse(name, "the Mat is empty");
    if (m.dims != 2) refuse(name, "a cv::Mat of " + std::to_string(m.dims) + " dimensions (prodeb reads 2-D images)");
    const int channels = m.channels();
    if (channels != 1 && channels != 3 && channels != 4)
        refuse(name, "a cv::Mat of " + std::to_string(channels) + " channels (prodeb reads 1, 3 (BGR) or 4 (BGRA) channels)");
    io_detail::Raster r;
    switch (m.depth()) {
        case CV_8U: r.type = io_detail::SampleType::u8; r.maxval = 255; break;
        case CV_16U: r.type = io_detail::SampleType::u16_native; r.maxval = 65535; break;
        case CV_32F:
            r.type = io_detail::host_is_little_endian() ? io_detail::SampleType::f32_le : io_detail::SampleType::f32_be;
            r.maxval = 1;
            break;
        default: refuse(name, "a cv::Mat of " + depth_name(m.depth()) + " samples (prodeb reads CV_8U, CV_16U and CV_32F)");
    }
    io_detail::check_pixel_limit(static_cast<std::uint64_t>(m.cols), static_cast<std::uint64_t>(m.rows), 
                                 ReadOptions{std::numeric_limits<std::size_t>::max(), std::numeric_limits<std::size_t>::max()}, name);
    r.height = static_cast<std::size_t>(m.rows);
    r.width = static_cast<std::size_t>(m.cols);
    r.channels = static_cast<std::size_t>(channels);
    r.bgr = channels >= 3;
    r.data = m.data;
    r.row_bytes = m.step[0];
    return r;
}

/// The planes interleaved into a new Mat of `depth` (B, G, R for three planes).
inline cv::Mat interleave(std::span<const Image* const> planes, int depth, const WriteOptions& o, const std::string& name) {
    const Image& first = *planes[0];
    if (first.empty()) refuse(name, "cannot convert an empty image");
    for (const Image* p : planes) require_same_size(first, *p, "converting '" + name + "' to a cv::Mat");
    if (depth != CV_8U && depth != CV_16U && depth != CV_32F)
        refuse(name, "cannot write a cv::Mat of " + depth_name(depth) + " samples (prodeb writes CV_8U, CV_16U and CV_32F)");
    const int c = static_cast<int>(planes.size());
    cv::Mat out(mat_size(first.height(), name), mat_size(first.width(), name), CV_MAKETYPE(depth, c));
    for (std::size_t y = 0; y < first.height(); ++y) {
        unsigned char* row = out.ptr(static_cast<int>(y));
        for (std::size_t x = 0; x < first.width(); ++x)
            for (int k = 0; k < c; ++k) {
                const float v = (*planes[c == 3 ? 2 - k : k])(y, x);  // B, G, R
                const std::size_t i = x * static_cast<std::size_t>(c) + static_cast<std::size_t>(k);
                if (depth == CV_32F) {
                    if (!std::isfinite(v)) io_detail::non_finite(name, v, y, x);
                    reinterpret_cast<float*>(row)[i] = v;
                } else if (depth == CV_8U) {
                    row[i] = static_cast<unsigned char>(io_detail::quantise(v, 255.0, o, name, y, x));
                } else {
                    reinterpret_cast<std::uint16_t*>(row)[i] = static_cast<std::uint16_t>(io_detail::quantise(v, 65535.0, o, name, y, x));
                }
            }
    }
    return out;
}

}  // namespace opencv_detail

// ---- views (no copy) ------------------------------------------------------------------------

/// A cv::Mat header over img's pixels (CV_32FC1, CV_8UC1 or CV_16UC1): writes go to img.
template <class T>
cv::Mat mat_view(BasicImage<T>& img) {
    if (img.empty()) throw std::invalid_argument("prodeb: mat_view of an empty image");
    return cv::Mat(opencv_detail::mat_size(img.height(), "mat_view"), opencv_detail::mat_size(img.width(), "mat_view"),
                   CV_MAKETYPE(opencv_detail::depth_of<T>(), 1), img.data(), img.width() * sizeof(T));
}

/// Views of the three planes in OpenCV's order {B, G, R} (cv::merge makes a BGR Mat of them).
inline std::array<cv::Mat, 3> bgr_plane_views(RgbImage& rgb) {
    require_rgb_planes(rgb, "bgr_plane_views");
    return {mat_view(rgb[2]), mat_view(rgb[1]), mat_view(rgb[0])};
}

// ---- cv::Mat → prodeb (one pass over a view of the Mat's samples) -----------------------------

/// A grey image: the Mat's values (Rec. 601 luma of B, G, R for colour Mats) in [0,1] units.
inline Image image_from_mat(const cv::Mat& m, const std::string& name = "cv::Mat") {
    const io_detail::Raster r = opencv_detail::raster_view(m, name);
    return io_detail::raster_to_luma(r, io_detail::unit_scale(r), name);
}

/// R, G, B planes (a 1-channel Mat gives three equal planes), and whether the Mat has colour
/// channels (3 or 4), like read_image_planes.
inline ImagePlanes planes_from_mat(const cv::Mat& m, const std::string& name = "cv::Mat") {
    const io_detail::Raster r = opencv_detail::raster_view(m, name);
    return {io_detail::raster_to_rgb(r, io_detail::unit_scale(r), name), r.channels >= 3};
}

/// planes_from_mat's planes.
inline RgbImage rgb_from_mat(const cv::Mat& m, const std::string& name = "cv::Mat") { return planes_from_mat(m, name).rgb; }

// ---- prodeb → cv::Mat (a new Mat) -------------------------------------------------------------

/// A 1-channel Mat of `depth` (CV_8U, CV_16U or CV_32F) holding img.
inline cv::Mat mat_from_image(const Image& img, int depth = CV_8U, const WriteOptions& o = {}, const std::string& name = "image") {
    const Image* planes[1] = {&img};
    return opencv_detail::interleave(planes, depth, o, name);
}

/// A 3-channel BGR Mat of `depth` holding the planes.
inline cv::Mat mat_from_rgb(const RgbImage& rgb, int depth = CV_8U, const WriteOptions& o = {}, const std::string& name = "image") {
    const Image* planes[3] = {&rgb[0], &rgb[1], &rgb[2]};
    return opencv_detail::interleave(planes, depth, o, name);
}

}  // namespace opencv
PRODEB_END_NAMESPACE
