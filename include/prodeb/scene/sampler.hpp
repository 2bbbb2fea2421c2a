// SPDX-License-Identifier: MIT
// prodeb — the training-scene sampler (docs/design.md §1 "images × depth maps ─► scene sampler", §6).
//
// SceneSampler loads an image folder (as luma, once) and a depth folder (once), then draws samples
// {T, depth, h, σ-map, a, R = F(T) + n} on the fly. A sample is a pure function of (seed, split,
// index): its random numbers come from SceneRng::for_item(seed, split, index), so samples can be
// drawn in any order, and batch() draws them on all cores with parallel_for and gets exactly what
// a serial loop gets.
//
// Per sample, in this order:
//   1. an image, uniformly from the split; a crop of options.crop at a uniform position;
//      a left–right mirror with probability ½ (image_flips);
//   2. a depth map: procedural with probability procedural_probability (a uniform shape,
//      depth_sources.hpp), else a file of the split, uniformly, through augmented_depth_crop;
//   3. the focus h (random_focus over options.focus);
//   4. the blur gain λg·255, uniform in [blur_gain_min, blur_gain_max]: σ = λg·|D − h|;
//   5. the noise: σn uniform in [noise_min, noise_max], made spatially non-uniform (the paper's
//      "non-uniform spatial noise") as σn(i,j) = σn·(1 + noise_variation·f(i,j)), f a smooth random
//      field in [−1, 1];
//   6. subsurface scattering with probability subsurface_probability, its fraction uniform in
//      [0, subsurface_fraction_max] (profile: options.subsurface_lobes);
//   7. a misregistration shift, each axis uniform in [−misregistration_max, misregistration_max];
//   8. the noise seed;
//   9. the blur family, uniformly from options.blur_families (drawn only when there are several),
//      and its random parameters (random_blur_model): the defocus PSF's shape and, for the
//      families with a scattering tail, its fraction (which then replaces step 6's).
// With the default families {gauss} steps 1–8 are all there is, so those samples are unchanged.
// Target augmentation (the fine-tuning recipe of docs/prodebnet_training.md; all off by default) draws from its own stream,
// SceneRng::for_item(seed, 16 + split, index), so it changes nothing else of a sample. After step 1:
//   a. with probability synthetic_probability the target is replaced by synthetic content (edges,
//      lines, discs, stripes, text: synthetic_content.hpp);
//   b. target_rotations (square crops): a uniform number of quarter turns;
//   c. gamma: T ← T^γ, γ log-uniform in [gamma_min, gamma_max];
//   d. contrast: T ← m + c·(T − m), c uniform in [contrast_min, 1], m the crop's mean (stays in [0, 1]).
// Stages left at their identity (no scattering, no shift, σn = 0) are skipped by the scene.
//
// The validation split is fixed: with validation_every = k > 0, the files at positions k−1,
// 2k−1, … of each folder sorted by file name (byte order) are held out, in both folders; the rest
// are the training split. k = 0 holds nothing out.
//
// Files: regular files whose extension is .png .jpg .jpeg .bmp .pgm .ppm .pnm or .pfm
// (case-insensitive); others (README, MANIFEST, sub-folders) are ignored. Missing or empty
// folders, unreadable files, images smaller than the crop and depth values outside [0, 255] are
// std::runtime_error naming the folder or file; bad options std::invalid_argument.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"
#include "prodeb/io/image_io.hpp"
#include "prodeb/scene/augment.hpp"
#include "prodeb/scene/blur_family.hpp"
#include "prodeb/scene/depth_sources.hpp"
#include "prodeb/scene/maps.hpp"
#include "prodeb/scene/rng.hpp"
#include "prodeb/scene/scene.hpp"
#include "prodeb/scene/stages.hpp"
#include "prodeb/scene/synthetic_content.hpp"
#include "prodeb/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

PRODEB_BEGIN_NAMESPACE

struct SamplerOptions {
    Extent crop{256, 256};                  ///< size of T and of every map
    double noise_min = 0.0;                 ///< σn range (images in [0, 1])
    double noise_max = 0.02;
    double noise_variation = 0.5;           ///< in [0, 1]: 0 = spatially uniform σn
    double blur_gain_min = 3.0;             ///< λg·255 range (docs/design.md §3 default 3)
    double blur_gain_max = 3.0;
    double atten_gain = 0.15;               ///< λi
    double atten_offset = 1.0;              ///< α
    double procedural_probability = 0.5;    ///< share of procedural depth maps
    FocusRange focus = FocusRange::depth_range;
    ProceduralDepthOptions procedural{};
    DepthAugmentOptions depth_augment{};
    bool image_flips = true;
    double subsurface_probability = 0.0;
    double subsurface_fraction_max = 0.5;
    std::vector<SubsurfaceLobe> subsurface_lobes = SubsurfaceParams{}.lobes;
    double misregistration_max = 0.0;       ///< px per axis; 0 = none
    std::vector<BlurFamily> blur_families = {BlurFamily::gauss};  ///< drawn uniformly per sample
    double synthetic_probability = 0.0;     ///< share of synthetic targets
    bool target_rotations = false;          ///< quarter turns of T (square crops only)
    double gamma_min = 1.0;                 ///< T ← T^γ, γ log-uniform in [gamma_min, gamma_max]
    double gamma_max = 1.0;
    double contrast_min = 1.0;              ///< contrast factor uniform in [contrast_min, 1]
    std::size_t validation_every = 10;      ///< k: every k-th file by name is validation; 0 = none
    std::uint64_t seed = 0;
    ReadOptions read{};
};

enum class Split : std::uint64_t { training = 0, validation = 1 };

/// A family's parameters drawn at random (the training distribution): pillbox and gauss have none;
/// anisotropic: aspect uniform in [0.3, 1], angle uniform in [0°, 180°); subsurface: fraction
/// uniform in [0.05, fraction_max]; mixture: pillbox share uniform in [0, 1] and a tail fraction
/// uniform in [0, fraction_max / 2].
inline BlurModel random_blur_model(BlurFamily f, SceneRng& rng, double fraction_max, const std::vector<SubsurfaceLobe>& lobes) {
    BlurModel m = blur_model(f);
    m.subsurface.lobes = lobes;
    switch (f) {
        case BlurFamily::gauss:
        case BlurFamily::pillbox: break;
        case BlurFamily::anisotropic:
            m.shape.aspect = rng.uniform(0.3, 1.0);
            m.shape.angle_degrees = rng.uniform(0.0, 180.0);
            break;
        case BlurFamily::subsurface: m.subsurface.fraction = rng.uniform(std::min(0.05, fraction_max), fraction_max); break;
        case BlurFamily::mixture:
            m.shape.pillbox_share = rng.uniform(0.0, 1.0);
            m.subsurface.fraction = rng.uniform(0.0, 0.5 * fraction_max);
            break;
    }
    return m;
}

/// The scene a sampler draws: everything docs/design.md §3 and §6 name.
using SamplerScene = TrainingScene<Defocus, Subsurface, Attenuation, Misregistration, Noise>;

struct SceneSample {
    Image target;          ///< T: the crop, in [0, 1]
    Image depth;           ///< D in [0, 255]
    Image observed;        ///< R = scene.apply(T): F(T) (+ scattering, shift) + noise, not clipped
    double focus = 0.0;    ///< h
    double blur_gain = 0.0;
    double noise_sigma = 0.0;  ///< σn before its spatial variation
    double subsurface_fraction = 0.0;
    bool synthetic = false;  ///< T is synthetic content, not a crop of an image
    BlurFamily blur_family = BlurFamily::gauss;
    BlurModel blur;        ///< the family's drawn parameters (blur.subsurface.fraction = subsurface_fraction)
    double shift_y = 0.0, shift_x = 0.0;
    SamplerScene scene;    ///< the stages that made R; scene.apply_model / adjoint_model are F and Fᵀ
    std::size_t image_index = 0;  ///< into image_files(split)
    std::string depth_source;     ///< a depth file name, or "procedural:<shape>"

    const Image& sigma() const { return scene.stage<Defocus>().sigma(); }
    const Image& attenuation() const { return scene.stage<Attenuation>().map(); }
};

/// File extensions read as images (case-insensitive): .png .jpg .jpeg .bmp .pgm .ppm .pnm .pfm.
inline bool is_image_file_name(const std::filesystem::path& p) {
    const std::string ext = lower_extension(p.string());
    for (const char* e : {".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".pnm", ".pfm"})
        if (ext == e) return true;
    return false;
}

/// The image files of a folder (regular files with an image extension, not hidden), sorted by
/// file name (byte order) — the one listing behind the sampler's split and `prodeb eval`'s, so
/// both see the same files in the same order. `what` names the folder in errors ("image folder").
/// std::runtime_error when the folder does not exist, is not a folder, or has no image file.
inline std::vector<std::filesystem::path> list_image_files(const std::string& dir, const std::string& what = "image folder") {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::exists(dir, ec)) throw std::runtime_error("prodeb: " + what + " '" + dir + "' does not exist");
    if (!fs::is_directory(dir, ec)) throw std::runtime_error("prodeb: " + what + " '" + dir + "' is not a folder");
    std::vector<fs::path> files;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const fs::path& p = it->path();
        const std::string name = p.filename().string();
        if (name.empty() || name[0] == '.') continue;
        std::error_code ec2;
        if (fs::is_regular_file(it->status(ec2)) && is_image_file_name(p)) files.push_back(p);
    }
    if (ec) throw std::runtime_error("prodeb: " + what + " '" + dir + "' cannot be listed: " + ec.message());
    if (files.empty())
        throw std::runtime_error("prodeb: " + what + " '" + dir + "' has no image files (.png, .jpg, .jpeg, .bmp, .pgm, .ppm, .pnm, .pfm)");
    std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) { return a.filename().string() < b.filename().string(); });
    return files;
}

namespace detail {
/// The sampler's folders: an empty path is named as missing, the rest is list_image_files.
inline std::vector<std::filesystem::path> sampler_files(const std::string& dir, const std::string& what) {
    if (dir.empty()) throw std::runtime_error("prodeb: SceneSampler: no " + what + " folder given");
    return list_image_files(dir, "SceneSampler: " + what + " folder");
}

/// Loads every file with `load` on all cores; the first failure in file order is rethrown.
template <class Load>
std::vector<Image> load_all(const std::vector<std::filesystem::path>& files, Load load) {
    std::vector<Image> out(files.size());
    std::vector<std::exception_ptr> err(files.size());
    parallel_for(files.size(), [&](std::size_t b, std::size_t e) {
        for (std::size_t k = b; k < e; ++k) {
            try {
                out[k] = load(files[k].string());
            } catch (...) {
                err[k] = std::current_exception();
            }
        }
    });
    for (const std::exception_ptr& p : err)
        if (p) std::rethrow_exception(p);
    return out;
}

inline void check_range(double lo, double hi, double min_allowed, double max_allowed, const char* name) {
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo >= min_allowed && hi <= max_allowed && lo <= hi))
        throw std::invalid_argument(std::string("prodeb: SamplerOptions: ") + name + " range [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                    "] must be finite, ordered and within [" + std::to_string(min_allowed) + ", " + std::to_string(max_allowed) + "]");
}
}  // namespace detail

class SceneSampler {
public:
    /// Loads the folders (see the file comment). depth_dir may be empty only when
    /// procedural_probability is 1 (procedural depth maps only).
    SceneSampler(const std::string& image_dir, const std::string& depth_dir, SamplerOptions o = {}) : o_(std::move(o)) {
        validate_options();
        const auto images = detail::sampler_files(image_dir, "image");
        std::vector<Image> loaded = detail::load_all(images, [&](const std::string& p) { return read_image(p, o_.read); });
        for (std::size_t k = 0; k < images.size(); ++k) {
            if (loaded[k].height() < o_.crop.h || loaded[k].width() < o_.crop.w)
                throw std::runtime_error("prodeb: SceneSampler: image '" + images[k].string() + "' is " + to_string(loaded[k].extent()) +
                                         ", smaller than the crop " + to_string(o_.crop));
        }
        assign(images, loaded, image_names_, images_);
        if (!depth_dir.empty() || o_.procedural_probability < 1.0) {
            const auto depths = detail::sampler_files(depth_dir, "depth");
            std::vector<Image> dl = detail::load_all(depths, [&](const std::string& p) { return load_depth_map(p, o_.read); });
            assign(depths, dl, depth_names_, depths_);
        }
        if (images_[0].empty()) throw std::runtime_error("prodeb: SceneSampler: the training split of image folder '" + image_dir + "' is empty");
        if (o_.procedural_probability < 1.0 && depths_[0].empty())
            throw std::runtime_error("prodeb: SceneSampler: the training split of depth folder '" + depth_dir + "' is empty");
    }

    const SamplerOptions& options() const noexcept { return o_; }
    /// File names (without folder) of a split's images / depth maps, in sorted order.
    const std::vector<std::string>& image_files(Split s = Split::training) const { return image_names_[index(s)]; }
    const std::vector<std::string>& depth_files(Split s = Split::training) const { return depth_names_[index(s)]; }
    /// A loaded image (luma) or depth map of a split.
    const Image& image(std::size_t k, Split s = Split::training) const { return images_[index(s)].at(k); }
    const Image& depth_map(std::size_t k, Split s = Split::training) const { return depths_[index(s)].at(k); }

    /// The sample of (options.seed, split, index). Thread-safe.
    SceneSample sample(std::uint64_t i, Split split = Split::training) const {
        const std::size_t si = index(split);
        if (images_[si].empty())
            throw std::runtime_error(std::string("prodeb: SceneSampler: the ") + (split == Split::training ? "training" : "validation") +
                                     " split has no images (validation_every = " + std::to_string(o_.validation_every) + ")");
        SceneRng rng = SceneRng::for_item(o_.seed, static_cast<std::uint64_t>(split), i);
        SceneSample s;
        const Extent c = o_.crop;
        // 1. the target
        s.image_index = static_cast<std::size_t>(rng.below(images_[si].size()));
        const Image& img = images_[si][s.image_index];
        const std::size_t y0 = static_cast<std::size_t>(rng.below(img.height() - c.h + 1));
        const std::size_t x0 = static_cast<std::size_t>(rng.below(img.width() - c.w + 1));
        s.target = crop(img, y0, x0, c.h, c.w);
        if (o_.image_flips && rng.bernoulli(0.5)) s.target = flip_horizontal(s.target);
        augment_target(s, i, split);
        // 2. the depth map
        if (rng.bernoulli(o_.procedural_probability)) {
            DepthShape shape{};
            s.depth = random_procedural_depth(c, rng, &shape, o_.procedural);
            s.depth_source = "procedural:" + std::string(to_string(shape));
        } else {
            if (depths_[si].empty())
                throw std::runtime_error(std::string("prodeb: SceneSampler: the ") + (split == Split::training ? "training" : "validation") +
                                         " split has no depth maps (validation_every = " + std::to_string(o_.validation_every) + ")");
            const std::size_t d = static_cast<std::size_t>(rng.below(depths_[si].size()));
            s.depth = augmented_depth_crop(depths_[si][d], c, rng, o_.depth_augment);
            s.depth_source = depth_names_[si][d];
        }
        // 3.–4. focus and blur gain
        s.focus = random_focus(s.depth, rng, o_.focus);
        s.blur_gain = rng.uniform(o_.blur_gain_min, o_.blur_gain_max);
        // 5. noise level and its spatial variation
        s.noise_sigma = rng.uniform(o_.noise_min, o_.noise_max);
        Image noise_map;
        if (o_.noise_variation > 0.0 && s.noise_sigma > 0.0) {
            noise_map = smooth_random_field(c, rng, -1.0, 1.0);
            for (std::size_t k = 0; k < noise_map.size(); ++k)
                noise_map[k] = static_cast<float>(s.noise_sigma * (1.0 + o_.noise_variation * static_cast<double>(noise_map[k])));
        }
        // 6.–8. scattering, shift, noise seed
        const bool scatter = rng.bernoulli(o_.subsurface_probability);
        const double fraction = rng.uniform(0.0, o_.subsurface_fraction_max);
        s.subsurface_fraction = scatter ? fraction : 0.0;
        s.shift_y = rng.uniform(-o_.misregistration_max, o_.misregistration_max);
        s.shift_x = rng.uniform(-o_.misregistration_max, o_.misregistration_max);
        const std::uint64_t noise_seed = rng.next();
        // 9. the blur family and its parameters
        const std::size_t nf = o_.blur_families.size();
        s.blur_family = nf > 1 ? o_.blur_families[static_cast<std::size_t>(rng.below(nf))] : o_.blur_families.front();
        if (s.blur_family != BlurFamily::gauss) {
            s.blur = random_blur_model(s.blur_family, rng, o_.subsurface_fraction_max, o_.subsurface_lobes);
            if (s.blur_family == BlurFamily::subsurface || s.blur_family == BlurFamily::mixture) s.subsurface_fraction = s.blur.subsurface.fraction;
        }
        s.blur.subsurface = {s.subsurface_fraction, o_.subsurface_lobes};

        SceneParams p;
        p.blur_gain = s.blur_gain;
        p.atten_gain = o_.atten_gain;
        p.atten_offset = o_.atten_offset;
        s.scene.stage<Defocus>().set_options({s.blur.shape});
        s.scene.set_from_depth(s.depth, s.focus, p);
        s.scene.stage<Subsurface>().set(s.blur.subsurface);
        s.scene.stage<Misregistration>().set(s.shift_y, s.shift_x);
        if (noise_map.empty()) s.scene.stage<Noise>().set(s.noise_sigma, noise_seed);
        else s.scene.stage<Noise>().set(std::move(noise_map), noise_seed);
        s.scene.apply(s.target, s.observed);
        return s;
    }

    /// Samples first … first+count−1 of a split, drawn in parallel; identical to a serial loop.
    std::vector<SceneSample> batch(std::uint64_t first, std::size_t count, Split split = Split::training) const {
        std::vector<SceneSample> out(count);
        std::vector<std::exception_ptr> err(count);
        parallel_for(count, [&](std::size_t b, std::size_t e) {
            for (std::size_t k = b; k < e; ++k) {
                try {
                    out[k] = sample(first + k, split);
                } catch (...) {
                    err[k] = std::current_exception();
                }
            }
        });
        for (const std::exception_ptr& p : err)
            if (p) std::rethrow_exception(p);
        return out;
    }

private:
    static std::size_t index(Split s) { return s == Split::training ? 0 : 1; }

    // Steps a–d of the file comment, from their own stream.
    void augment_target(SceneSample& s, std::uint64_t i, Split split) const {
        const bool any = o_.synthetic_probability > 0.0 || o_.target_rotations || o_.gamma_min != 1.0 || o_.gamma_max != 1.0 || o_.contrast_min != 1.0;
        if (!any) return;
        SceneRng aug = SceneRng::for_item(o_.seed, 16 + static_cast<std::uint64_t>(split), i);
        if (aug.bernoulli(o_.synthetic_probability)) {
            s.target = synthetic_target(o_.crop, aug);
            s.synthetic = true;
        }
        if (o_.target_rotations && o_.crop.h == o_.crop.w) s.target = rotate90(s.target, static_cast<int>(aug.below(4)));
        if (o_.gamma_min != 1.0 || o_.gamma_max != 1.0) {
            const double g = std::exp(aug.uniform(std::log(o_.gamma_min), std::log(o_.gamma_max)));
            for (std::size_t k = 0; k < s.target.size(); ++k) s.target[k] = static_cast<float>(std::pow(static_cast<double>(s.target[k]), g));
        }
        if (o_.contrast_min != 1.0) {
            const double c = aug.uniform(o_.contrast_min, 1.0);
            double m = 0.0;
            for (std::size_t k = 0; k < s.target.size(); ++k) m += s.target[k];
            m /= static_cast<double>(s.target.size());
            for (std::size_t k = 0; k < s.target.size(); ++k) s.target[k] = static_cast<float>(m + c * (static_cast<double>(s.target[k]) - m));
        }
    }

    bool held_out(std::size_t k) const { return o_.validation_every > 0 && k % o_.validation_every == o_.validation_every - 1; }

    void assign(const std::vector<std::filesystem::path>& files, std::vector<Image>& loaded, std::vector<std::string> (&names)[2],
                std::vector<Image> (&imgs)[2]) const {
        for (std::size_t k = 0; k < files.size(); ++k) {
            const std::size_t s = held_out(k) ? 1 : 0;
            names[s].push_back(files[k].filename().string());
            imgs[s].push_back(std::move(loaded[k]));
        }
    }

    void validate_options() const {
        if (o_.crop.h == 0 || o_.crop.w == 0) throw std::invalid_argument("prodeb: SamplerOptions: crop " + to_string(o_.crop) + " is empty");
        detail::check_range(o_.noise_min, o_.noise_max, 0.0, 1e6, "noise");
        detail::check_range(o_.noise_variation, o_.noise_variation, 0.0, 1.0, "noise_variation");
        detail::check_range(o_.blur_gain_min, o_.blur_gain_max, 0.0, max_blur_sigma, "blur_gain");
        detail::check_range(o_.procedural_probability, o_.procedural_probability, 0.0, 1.0, "procedural_probability");
        detail::check_range(o_.subsurface_probability, o_.subsurface_probability, 0.0, 1.0, "subsurface_probability");
        detail::check_range(o_.subsurface_fraction_max, o_.subsurface_fraction_max, 0.0, 1.0, "subsurface_fraction_max");
        detail::check_range(o_.misregistration_max, o_.misregistration_max, 0.0, Misregistration::max_shift, "misregistration_max");
        SceneParams p;
        p.atten_gain = o_.atten_gain;
        p.atten_offset = o_.atten_offset;
        validate(p);
        // Ri = λi·D/255 + α must stay > 0 over D ∈ [0, 255].
        if (!(o_.atten_offset + std::min(0.0, o_.atten_gain) > 0.0))
            throw std::invalid_argument("prodeb: SamplerOptions: atten_gain + atten_offset must be > 0 (Ri > 0 at D = 255)");
        Subsurface check;
        check.set({o_.subsurface_fraction_max, o_.subsurface_lobes});
        if (o_.blur_families.empty()) throw std::invalid_argument("prodeb: SamplerOptions: blur_families is empty");
        detail::check_range(o_.synthetic_probability, o_.synthetic_probability, 0.0, 1.0, "synthetic_probability");
        detail::check_range(o_.gamma_min, o_.gamma_max, 0.1, 10.0, "gamma");
        detail::check_range(o_.contrast_min, o_.contrast_min, 0.0, 1.0, "contrast_min");
    }

    SamplerOptions o_;
    std::vector<std::string> image_names_[2], depth_names_[2];
    std::vector<Image> images_[2], depths_[2];
};

PRODEB_END_NAMESPACE
