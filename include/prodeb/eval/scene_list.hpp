// SPDX-License-Identifier: MIT
// prodeb — the scenes of an evaluation (`prodeb eval`): targets × depth maps × focus values.
//
// Targets: image files of a folder (sorted by file name, at most max_images), read as luma (and,
// with colour, as R, G, B planes cut the same way), and cut to crop×crop: the centre window, or
// with random_crop a window drawn from (seed, image index).
// An image smaller than the crop is first scaled up (bilinear) until its shorter side is the crop.
// Depth maps: files of a folder (sorted; at most max_depths), scaled (bilinear) so that their
// shorter side is the crop, then centre-cropped: the whole scene's depth structure at the target's
// scale; and/or procedural maps (scene/depth_sources.hpp): procedural_per_shape maps of every shape,
// map k of shape s drawn from SceneRng::for_item(seed, 1000 + s, k).
// Focus values, per depth map: `auto` is its 25th, 50th (the median, the CLI's default focus) and
// 75th percentile; `median` the median alone; or fixed values in [0, 255] for every map.
// The scene list is the full product, in the order target, depth map, focus value.
#pragma once

#include "prodeb/colour/ycbcr.hpp"
#include "prodeb/config.hpp"
#include "prodeb/decimal.hpp"
#include "prodeb/eval/statistics.hpp"
#include "prodeb/image.hpp"
#include "prodeb/io/image_io.hpp"
#include "prodeb/scene/augment.hpp"
#include "prodeb/scene/depth_sources.hpp"
#include "prodeb/scene/rng.hpp"
#include "prodeb/scene/sampler.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace eval {

/// An image with the name it is reported under (a file name, or e.g. "procedural:sphere_cap#0").
struct NamedImage {
    std::string name;
    Image image;
};

/// How the focus values of each depth map are chosen.
struct FocusChoice {
    enum class Mode { percentiles, fixed };
    Mode mode = Mode::percentiles;
    std::vector<double> values{25.0, 50.0, 75.0};  ///< percentiles in [0, 100], or fixed focus values in [0, 255]

    static FocusChoice automatic() { return {}; }
    static FocusChoice median_only() { return {Mode::percentiles, {50.0}}; }
    static FocusChoice fixed_values(std::vector<double> v) { return {Mode::fixed, std::move(v)}; }
};

/// "auto" → 25th/50th/75th percentiles, "median" → the 50th, otherwise a comma-separated list of
/// focus values in [0, 255]. std::invalid_argument for anything else.
inline FocusChoice parse_focus_choice(std::string_view text) {
    if (text == "auto") return FocusChoice::automatic();
    if (text == "median") return FocusChoice::median_only();
    std::vector<double> v;
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t comma = std::min(text.find(',', start), text.size());
        const std::string item(text.substr(start, comma - start));
        const double d = parse_decimal(item).value_or(-1.0);
        if (!(d >= 0.0 && d <= 255.0))
            throw std::invalid_argument("prodeb: focus values: '" + item + "' is not a number in [0, 255] (expected auto, median or a list like 64,128,192)");
        v.push_back(d);
        start = comma + 1;
    }
    return FocusChoice::fixed_values(std::move(v));
}

/// The focus values of one depth map.
inline std::vector<double> focus_values(const Image& depth, const FocusChoice& c) {
    if (c.values.empty()) throw std::invalid_argument("prodeb: focus values: the list is empty");
    if (c.mode == FocusChoice::Mode::fixed) {
        for (double h : c.values)
            if (!(h >= 0.0 && h <= 255.0)) throw std::invalid_argument("prodeb: focus value " + std::to_string(h) + " is outside [0, 255]");
        return c.values;
    }
    std::vector<double> out;
    for (double q : c.values) out.push_back(percentile(depth, q));
    return out;
}

struct SceneListOptions {
    std::size_t crop = 256;                 ///< targets and depth maps are crop×crop (≥ 16)
    bool random_crop = false;               ///< false: centre crop of each target
    std::size_t max_images = 0;             ///< 0: every image of the folder
    std::size_t max_depths = 0;             ///< 0: every depth map of the folder
    std::size_t procedural_per_shape = 0;   ///< procedural depth maps of every shape
    FocusChoice focus = FocusChoice::automatic();
    std::uint64_t seed = 0;
    /// Which files of both folders: all, or the training / validation split of the scene sampler
    /// (SamplerOptions::validation_every: positions k−1, 2k−1, … of the sorted list are validation),
    /// so that a model can be evaluated on exactly the files its training held out.
    enum class Split { all, training, validation } split = Split::all;
    std::size_t validation_every = 10;      ///< k of the split (≥ 1 unless split is all)
    bool colour = false;                    ///< also keep each target's R, G, B planes (colour evaluation)
    ReadOptions read{};                     ///< limits for every target and depth file read
};

namespace detail {
/// Keeps the files of one split (see SceneListOptions::split); applied before max_images/max_depths.
inline std::vector<std::filesystem::path> select_split(std::vector<std::filesystem::path> files, const SceneListOptions& o, const char* what) {
    if (o.split == SceneListOptions::Split::all) return files;
    if (o.validation_every == 0) throw std::invalid_argument("prodeb: a training/validation split needs validation_every >= 1");
    const bool want_validation = o.split == SceneListOptions::Split::validation;
    std::vector<std::filesystem::path> kept;
    for (std::size_t k = 0; k < files.size(); ++k)
        if ((k % o.validation_every == o.validation_every - 1) == want_validation) kept.push_back(files[k]);
    if (kept.empty())
        throw std::runtime_error(std::string("prodeb: the ") + (want_validation ? "validation" : "training") + " split of the " + what + " is empty (" +
                                 std::to_string(files.size()) + " files, every " + std::to_string(o.validation_every) + "th held out)");
    return kept;
}
}  // namespace detail

/// One scene: indices into SceneSet's lists.
struct SceneRef {
    std::size_t target = 0, depth = 0;
    double focus = 0.0;
};

/// The loaded targets and depth maps and the scenes built from them.
struct SceneSet {
    std::vector<NamedImage> targets;  ///< T, crop×crop, in [0, 1]
    std::vector<NamedImage> depths;   ///< D, crop×crop, in [0, 255]
    std::vector<RgbImage> colour_targets;  ///< with SceneListOptions::colour: T's planes, the same window
    std::vector<SceneRef> scenes;

    /// "kodim23.png × procedural:cylinder#0, focus 127.5".
    std::string describe(const SceneRef& s) const {
        char buf[48];
        std::snprintf(buf, sizeof buf, ", focus %.4g", s.focus);
        return targets.at(s.target).name + " x " + depths.at(s.depth).name + buf;
    }
};

namespace detail {
/// Scales `img` up (bilinear) when a side is below `crop`, so that its shorter side is `crop`.
inline Image at_least(const Image& img, std::size_t crop) {
    if (img.height() >= crop && img.width() >= crop) return img;
    const double s = static_cast<double>(crop) / static_cast<double>(std::min(img.height(), img.width()));
    const auto side = [&](std::size_t n) { return std::max(crop, static_cast<std::size_t>(std::ceil(static_cast<double>(n) * s - 1e-9))); };
    return resize(img, side(img.height()), side(img.width()));
}

inline Image centre_crop(const Image& img, std::size_t crop) {
    return prodeb::crop(img, (img.height() - crop) / 2, (img.width() - crop) / 2, crop, crop);
}

inline void check_crop(std::size_t crop) {
    if (crop < 16 || crop > 8192) throw std::invalid_argument("prodeb: crop size " + std::to_string(crop) + " must be in [16, 8192]");
}
}  // namespace detail

/// A target cut from an image: the centre crop×crop window, or (random_crop) a window drawn from
/// SceneRng::for_item(seed, 1, index).
inline Image target_crop(const Image& img, std::size_t crop, bool random_crop, std::uint64_t seed, std::size_t index) {
    detail::check_crop(crop);
    const Image big = detail::at_least(img, crop);
    if (!random_crop) return detail::centre_crop(big, crop);
    SceneRng rng = SceneRng::for_item(seed, 1, index);
    const std::size_t y0 = static_cast<std::size_t>(rng.below(big.height() - crop + 1));
    const std::size_t x0 = static_cast<std::size_t>(rng.below(big.width() - crop + 1));
    return prodeb::crop(big, y0, x0, crop, crop);
}

/// A depth map fitted to crop×crop: scaled (bilinear) so that its shorter side is the crop, then
/// centre-cropped. Bilinear interpolation stays within the map's range, so the result is in [0, 255].
inline Image depth_fit(const Image& depth, std::size_t crop) {
    detail::check_crop(crop);
    if (depth.empty()) throw std::invalid_argument("prodeb: depth_fit: empty depth map");
    const double s = static_cast<double>(crop) / static_cast<double>(std::min(depth.height(), depth.width()));
    const auto side = [&](std::size_t n) { return std::max(crop, static_cast<std::size_t>(std::lround(static_cast<double>(n) * s))); };
    return detail::centre_crop(resize(depth, side(depth.height()), side(depth.width())), crop);
}

/// The procedural depth maps: n of every shape, crop×crop.
inline std::vector<NamedImage> procedural_depths(std::size_t n_per_shape, std::size_t crop, std::uint64_t seed) {
    detail::check_crop(crop);
    std::vector<NamedImage> out;
    for (std::size_t s = 0; s < depth_shapes.size(); ++s)
        for (std::size_t k = 0; k < n_per_shape; ++k) {
            SceneRng rng = SceneRng::for_item(seed, 1000 + s, k);
            out.push_back({"procedural:" + std::string(to_string(depth_shapes[s])) + "#" + std::to_string(k),
                           procedural_depth(depth_shapes[s], {crop, crop}, rng)});
        }
    return out;
}

/// Builds the scene product from loaded targets (already crop×crop) and depth maps (same size).
/// std::invalid_argument when either list is empty or the sizes differ.
inline SceneSet make_scene_set(std::vector<NamedImage> targets, std::vector<NamedImage> depths, const FocusChoice& focus) {
    if (targets.empty()) throw std::invalid_argument("prodeb: evaluation: no target images");
    if (depths.empty()) throw std::invalid_argument("prodeb: evaluation: no depth maps (give a depth folder and/or procedural depth maps)");
    SceneSet set;
    const Extent e = targets.front().image.extent();
    for (const NamedImage& t : targets)
        if (t.image.extent() != e)
            throw std::invalid_argument("prodeb: evaluation: target '" + t.name + "' is " + to_string(t.image.extent()) + ", expected " + to_string(e));
    for (const NamedImage& d : depths)
        if (d.image.extent() != e)
            throw std::invalid_argument("prodeb: evaluation: depth map '" + d.name + "' is " + to_string(d.image.extent()) + ", expected " + to_string(e));
    std::vector<std::vector<double>> h(depths.size());
    for (std::size_t j = 0; j < depths.size(); ++j) h[j] = focus_values(depths[j].image, focus);
    for (std::size_t i = 0; i < targets.size(); ++i)
        for (std::size_t j = 0; j < depths.size(); ++j)
            for (double f : h[j]) set.scenes.push_back({i, j, f});
    set.targets = std::move(targets);
    set.depths = std::move(depths);
    return set;
}

/// Loads the scenes from an image folder and a depth folder (empty `depth_dir`: procedural maps
/// only). std::runtime_error for unreadable folders or files, std::invalid_argument for no depth map.
inline SceneSet load_scene_set(const std::string& image_dir, const std::string& depth_dir, const SceneListOptions& o) {
    detail::check_crop(o.crop);
    std::vector<std::filesystem::path> files = detail::select_split(list_image_files(image_dir, "image folder"), o, "image folder");
    if (o.max_images > 0 && files.size() > o.max_images) files.resize(o.max_images);
    std::vector<NamedImage> targets;
    std::vector<RgbImage> colour_targets;
    for (std::size_t i = 0; i < files.size(); ++i) {
        auto cut = [&](const Image& img) { return target_crop(img, o.crop, o.random_crop, o.seed, i); };
        if (!o.colour) {
            targets.push_back({files[i].filename().string(), cut(read_image(files[i].string(), o.read))});
            continue;
        }
        // Colour: the file decoded once; the grey target is the luma of its planes (the colour
        // evaluation scores only the planes).
        const RgbImage rgb = read_image_rgb(files[i].string(), o.read);
        colour_targets.push_back({cut(rgb[0]), cut(rgb[1]), cut(rgb[2])});
        targets.push_back({files[i].filename().string(), luma_of(colour_targets.back())});
    }
    std::vector<NamedImage> depths;
    if (!depth_dir.empty()) {
        std::vector<std::filesystem::path> dfiles = detail::select_split(list_image_files(depth_dir, "depth folder"), o, "depth folder");
        if (o.max_depths > 0 && dfiles.size() > o.max_depths) dfiles.resize(o.max_depths);
        for (const auto& p : dfiles) depths.push_back({p.filename().string(), depth_fit(load_depth_map(p.string(), o.read), o.crop)});
    }
    for (NamedImage& d : procedural_depths(o.procedural_per_shape, o.crop, o.seed)) depths.push_back(std::move(d));
    SceneSet set = make_scene_set(std::move(targets), std::move(depths), o.focus);
    set.colour_targets = std::move(colour_targets);
    return set;
}

}  // namespace eval
PRODEB_END_NAMESPACE
