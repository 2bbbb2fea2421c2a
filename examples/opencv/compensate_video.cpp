// SPDX-License-Identifier: MIT
// Compensates every frame of a video read with cv::VideoCapture, for a static scene: a flat screen
// uniformly out of focus (Gaussian σ pixels), each colour channel through the shipped ProDebNet.
// The camera's view of each P is simulated with the forward model and compared with what the
// camera would see of the plain frame; the program fails unless compensation helps.
//
//     example_opencv_video IN_VIDEO OUT_VIDEO.avi MODEL.pdnm [SIGMA]
//
// Built only with OpenCV (CMake option PRODEB_OPENCV); uses include/ and interop/opencv.hpp.
#include <prodeb/prodeb.hpp>
#include <prodeb/interop/opencv.hpp>

#include <opencv2/videoio.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

int main(int argc, char** argv) {
    if (argc < 4 || argc > 5) {
        std::fprintf(stderr, "usage: %s IN_VIDEO OUT_VIDEO.avi MODEL.pdnm [SIGMA]\n", argv[0]);
        return 2;
    }
    try {
        double sigma = 1.5;
        if (argc == 5) {
            char* end = nullptr;
            sigma = std::strtod(argv[4], &end);
            if (end == argv[4] || *end != '\0' || !(sigma >= 0.0 && sigma <= 20.0))
                throw std::invalid_argument(std::string("SIGMA '") + argv[4] + "' must be a number in [0, 20]");
        }
        if (!std::filesystem::is_regular_file(argv[1])) throw std::runtime_error(std::string("'") + argv[1] + "': no such file");
        cv::VideoCapture in(argv[1]);
        if (!in.isOpened()) throw std::runtime_error(std::string("cannot open the video '") + argv[1] + "'");
        const prodeb::prodebnet::Model model = prodeb::prodebnet::Model::load_file(argv[3]);
        prodeb::prodebnet::Model::Context ctx;  // reused by every frame
        const double s = prodeb::SceneParams{}.target_scale;
        const prodeb::ColourSetup setup;        // no colour mixing, equal channel blurs
        std::optional<prodeb::ChannelForwardModels> scene;  // built at the first frame (its size)
        cv::VideoWriter out;
        cv::Mat frame;
        std::size_t frames = 0;
        double psnr_with = 0, psnr_without = 0, ms = 0;
        while (in.read(frame)) {
            const std::string name = "frame " + std::to_string(frames + 1);
            const prodeb::RgbImage target = prodeb::opencv::rgb_from_mat(frame, name);  // BGR 8-bit → R, G, B planes
            if (!scene) {
                const prodeb::Extent e = target[0].extent();
                scene.emplace(prodeb::Image(e, static_cast<float>(sigma)), prodeb::Image(e, 1.0f));
                const double fps = in.get(cv::CAP_PROP_FPS) > 0 ? in.get(cv::CAP_PROP_FPS) : 25.0;
                if (!out.open(argv[2], cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(frame.cols, frame.rows)))
                    throw std::runtime_error(std::string("cannot write the video '") + argv[2] + "'");
            }
            auto project = [&](const prodeb::Image& x, double blur_scale) { return scene->project(x, blur_scale); };
            const prodeb::RgbImage observed = prodeb::project_colour(target, setup, project);  // what the camera sees of the frame
            const auto t0 = std::chrono::steady_clock::now();
            const prodeb::ColourResult p = prodeb::compensate_colour(
                prodeb::ColourMode::per_channel, target, &observed, setup, s,
                [&](const prodeb::Image& t, const prodeb::Image* o, double) { return model.compensate(t, *o, ctx); });
            ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            out.write(prodeb::opencv::mat_from_rgb(p.projector));  // R, G, B planes → BGR 8-bit
            const prodeb::RgbImage want = prodeb::scaled_target(target, s);
            psnr_with += prodeb::psnr_rgb(prodeb::project_colour(p.projector, setup, project), want);
            psnr_without += prodeb::psnr_rgb(prodeb::project_colour(want, setup, project), want);
            ++frames;
        }
        if (frames == 0) throw std::runtime_error(std::string("the video '") + argv[1] + "' has no frames");
        const double n = static_cast<double>(frames);
        if (!(psnr_with > psnr_without)) {
            std::fprintf(stderr, "error: compensation did not improve the camera's view (%.2f dB with P, %.2f dB without)\n", psnr_with / n,
                         psnr_without / n);
            return 1;
        }
        std::printf("compensated %zu frames: camera's view %.2f dB PSNR with P, %.2f dB without; %.1f ms per frame\n", frames,
                    psnr_with / n, psnr_without / n, ms / n);
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
