// SPDX-License-Identifier: MIT
// The Winograd path end to end: the shipped model's P̂ with every 3×3 convolution direct against
// the automatic rule (Winograd F(4×1) on the wide layers), on the evaluation's scenes
// (eval::load_scene_set: centre crops, every image × every depth map, plus procedural depth
// maps), and what the difference does to the scores: SSIM and PSNR of F(P̂) against T'.
//
//   build/benchmarks/bench_conv_end_to_end --images DIR [--depths DIR] [--crop 256] [--max-images N]
//                                          [--model models/prodebnet_default.pdnm]
// Every image is paired with every depth map of DIR and with one procedural map of each shape.
#include "bench_common.hpp"

#include <prodeb/eval/scene_list.hpp>
#include <prodeb/prodebnet/model.hpp>
#include <prodeb/prodebnet/model_file.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

using namespace prodeb;

int main(int argc, char** argv) {
    std::string images, depths, model_path = "models/prodebnet_default.pdnm";
    eval::SceneListOptions o;
    o.procedural_per_shape = 1;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string k = argv[i], v = argv[i + 1];
        if (k == "--images") images = v;
        else if (k == "--depths") depths = v;
        else if (k == "--model") model_path = v;
        else if (k == "--crop") o.crop = std::stoul(v);
        else if (k == "--max-images") o.max_images = std::stoul(v);
        else {
            images.clear();
            break;
        }
    }
    if (images.empty() || argc % 2 == 0) {
        std::fprintf(stderr, "usage: bench_conv_end_to_end --images DIR [--depths DIR] [--crop N] [--max-images N] [--model FILE]\n");
        return 2;
    }
    const prodebnet::Model model = prodebnet::Model::load(prodebnet::read_model_file(model_path), model_path);
    const eval::SceneSet set = eval::load_scene_set(images, depths, o);
    const SceneParams params;
    double worst_dp = 0, worst_dssim = 0, worst_dpsnr = 0, sum_ssim[2] = {0, 0}, sum_psnr[2] = {0, 0};
    for (const eval::SceneRef& s : set.scenes) {
        const Image& t = set.targets[s.target].image;
        const Image& d = set.depths[s.depth].image;
        const ForwardModel f(sigma_map_from_depth(d, s.focus, params), attenuation_from_depth(d, params));
        const Image observed = f.apply(t);
        const Image ts = scaled_target(t, params.target_scale);
        Image p[2];
        const nn::Conv3x3Algorithm algorithms[2] = {nn::Conv3x3Algorithm::direct, nn::Conv3x3Algorithm::automatic};
        double q_ssim[2], q_psnr[2];
        for (int a = 0; a < 2; ++a) {
            nn::set_conv3x3_algorithm(algorithms[a]);
            p[a] = model.compensate(t, observed);
            const Image seen = f.apply(p[a]);
            q_ssim[a] = ssim(seen, ts);
            q_psnr[a] = psnr(seen, ts);
            sum_ssim[a] += q_ssim[a];
            sum_psnr[a] += q_psnr[a];
        }
        for (std::size_t i = 0; i < p[0].size(); ++i) worst_dp = std::max(worst_dp, double(std::abs(p[0][i] - p[1][i])));
        worst_dssim = std::max(worst_dssim, std::abs(q_ssim[0] - q_ssim[1]));
        worst_dpsnr = std::max(worst_dpsnr, std::abs(q_psnr[0] - q_psnr[1]));
    }
    const double n = double(set.scenes.size());
    std::printf("prodeb conv3x3 end to end (%s kernels): shipped model, %zu scenes of %zux%zu\n", PRODEB_ISA_NAME, set.scenes.size(), o.crop,
                o.crop);
    std::printf("| | direct | automatic (Winograd F(4x1)) | max per-scene difference |\n|---|---:|---:|---:|\n");
    std::printf("| P-hat | | | %.2e (max abs) |\n", worst_dp);
    std::printf("| mean SSIM(F(P), T') | %.6f | %.6f | %.2e |\n", sum_ssim[0] / n, sum_ssim[1] / n, worst_dssim);
    std::printf("| mean PSNR(F(P), T') dB | %.4f | %.4f | %.2e |\n", sum_psnr[0] / n, sum_psnr[1] / n, worst_dpsnr);
    return 0;
}
