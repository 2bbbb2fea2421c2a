// SPDX-License-Identifier: MIT
// prodeb project — R = F(X) (+ noise): what the camera sees when the projector shows X (docs/design.md §7).
#include "blur_args.hpp"
#include "colour_args.hpp"
#include "command.hpp"
#include "intensity_check.hpp"
#include "scene_args.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/scene/scene.hpp>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmd_project {  // named, not anonymous: the tool is built as a unity build
using namespace prodeb;

const std::string usage =
    std::string("usage: prodeb project --image X (--depth D [--focus H] [--blur-gain G] [--atten-gain L] | --sigma-map S --atten-map A)\n"
                "                      [--blur F] [--noise S] [--seed N] [--clip] [--target-scale S]\n"
                "                      [--colour MODE] [--colour-mixing M] [--channel-blur R,G,B] --out R\n\n"
                "Writes R = F(X) + n, what a coaxial camera sees when the projector shows X on the scene:\n"
                "F X = a * K(A X) (docs/design.md §3: A the exact spatially varying blur of the sigma map, Gaussian\n"
                "unless --blur says otherwise, K subsurface scattering (none unless the family has it), a = 1/Ri^2\n"
                "the inverse-square attenuation), n ~ N(0, S^2). X is used as given (no target scale).\n"
                "In colour (a colour X, or --colour luma/per-channel) each channel k is projected with\n"
                "sigma_k = s_k*sigma and mixed into the camera's colours: R = M [F_0 X_0, F_1 X_1, F_2 X_2] + n\n"
                "(channel k's noise uses seed N + k).\n\n"
                "  --image X      the projected image (any readable format); a grey X gives a grey R unless\n"
                "                 mixing or per-channel blur is asked for\n"
                "  --out R        .png (8-bit), .pgm (16-bit grey), .ppm (16-bit colour) or .pfm (float32),\n"
                "                 written atomically\n"
                "  --noise S      camera noise sigma >= 0 (default 0: none)\n"
                "  --seed N       noise seed, an integer >= 0 (default 0; needs --noise)\n"
                "  --clip         clamp R into [0,1] before writing. Without it, a .png/.pgm output whose\n"
                "                 values leave [0,1] (noise; blur overlap; an attenuation map above 1) is an\n"
                "                 error and nothing is written: use .pfm to keep every value.\n") +
    prodeb_cli::blur_options_help(20, prodeb_cli::BlurUse::one) + prodeb_cli::colour_options_help(20) +
    prodeb_cli::target_scale_help(20) +
    "                    accepted (and checked) like every command that builds F (docs/design.md\n"
    "                    §7); R does not depend on it because X is projected as given.\n";

bool integer_format(const std::string& ext) { return ext == ".png" || ext == ".pgm" || ext == ".ppm"; }

int run_project(const std::vector<std::string>& argv) {
    const prodeb_cli::Args args(
        argv,
        prodeb_cli::with_colour_options(prodeb_cli::with_blur_options(
            prodeb_cli::with_target_scale_option(prodeb_cli::with_scene_options({"image", "out", "noise", "seed"})), prodeb_cli::BlurUse::one)),
        {"clip"});
    (void)prodeb_cli::parse_target_scale(args);  // validated only: see --help
    const std::string image_path = args.required("image"), out_path = args.required("out");
    prodeb_cli::require_picture_extension(out_path, "out");
    const std::string ext = prodeb::lower_extension(out_path);
    const double noise = args.number("noise", 0.0, 0.0, 1e6);
    if (args.has("seed") && !args.has("noise")) throw prodeb_cli::UsageError("option --seed goes with --noise");
    const auto seed = static_cast<std::uint64_t>(args.integer("seed", 0, 0, LLONG_MAX - 2));
    const bool clip = args.flag("clip");
    const prodeb_cli::SceneOptions scene_opts = prodeb_cli::parse_scene_options(args);
    const prodeb_cli::BlurChoice blur = prodeb_cli::parse_blur_choice(args, prodeb_cli::BlurUse::one);
    const BlurFamily family = blur.families.front();
    const prodeb_cli::ColourChoice colour_choice = prodeb_cli::parse_colour_choice(args);

    // Usage is valid; from here on errors are runtime errors (exit 1).
    const ImagePlanes x = read_image_planes(image_path, prodeb_cli::resource_limits().read);
    prodeb_cli::check_intensities(x, prodeb_cli::IntensityKind::picture, "the image '" + image_path + "'");
    const bool colour = colour_choice.resolve(x.colour) != ColourMode::grey;
    prodeb_cli::check_picture_extension(out_path, colour, "out");
    const prodeb_cli::SceneMaps maps = prodeb_cli::load_scene_maps(scene_opts, x.rgb[0].extent(), "image '" + image_path + "'");
    auto project_plane = [&](const Image& plane, double blur_scale) {
        return surface_scene(blur_scaled_sigma(maps.sigma, blur_scale), maps.attenuation, blur.model(family)).apply_model(plane);
    };
    RgbImage r = colour ? project_colour(x.rgb, colour_choice.setup, project_plane) : grey_to_rgb(project_plane(luma_of(x.rgb), 1.0));
    const std::size_t planes = colour ? 3 : 1;
    for (std::size_t k = 0; k < planes; ++k) Noise(noise, seed + k).apply(r[k], r[k]);

    float lo = r[0][0], hi = r[0][0];
    std::size_t outside = 0, values = 0;
    for (std::size_t k = 0; k < planes; ++k) {
        const auto [l, h] = std::minmax_element(r[k].data(), r[k].data() + r[k].size());
        lo = std::min(lo, *l);
        hi = std::max(hi, *h);
        outside += static_cast<std::size_t>(std::count_if(r[k].data(), r[k].data() + r[k].size(), [](float v) { return v < 0.0f || v > 1.0f; }));
        values += r[k].size();
    }
    char range[160];
    std::snprintf(range, sizeof range, "%zu of %zu values outside [0,1] (min %g, max %g)", outside, values, static_cast<double>(lo),
                  static_cast<double>(hi));
    if (clip) {
        for (std::size_t k = 0; k < planes; ++k)
            for (std::size_t i = 0; i < r[k].size(); ++i) r[k][i] = std::min(1.0f, std::max(0.0f, r[k][i]));
    } else if (outside > 0 && integer_format(ext)) {
        throw std::runtime_error("prodeb: the result has " + std::string(range) + ", which a " + ext +
                                 " file cannot hold: write a .pfm, or pass --clip to clamp them; nothing was written");
    }
    if (!colour) r = grey_to_rgb(r[0]);  // every plane carries the noise of plane 0 (a .ppm of a grey result)
    prodeb_cli::write_picture(out_path, r, colour);
    std::printf("prodeb project: wrote '%s' (%s, %s) = F(X)%s; %s, blur %s; %s%s\n", out_path.c_str(), to_string(r[0].extent()).c_str(),
                colour ? "colour" : "grey", noise > 0.0 ? " + noise" : "", maps.description.c_str(), std::string(to_string(family)).c_str(), range,
                clip && outside > 0 ? ", clamped" : "");
    return 0;
}

const prodeb_cli::Registrar reg({"project", "apply the forward model: R = F(X) + noise, what the camera sees",
                                 usage + "\n" + prodeb_cli::scene_options_help() +
                                     "\nExit codes: 0 success, 1 runtime error (unreadable file, size mismatch, values\n"
                                     "a .png/.pgm cannot hold), 2 usage error.\n",
                                 run_project});
}  // namespace cmd_project
