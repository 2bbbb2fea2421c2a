// SPDX-License-Identifier: MIT
// Compensating pixels of your own: a prodeb::Image made from a pointer and a row stride (an 8-bit
// grey buffer with padded rows, as cameras and GUI toolkits hand them out), compensated with the
// classical method for a known scene, and P written back into such a buffer. Only the single
// header is needed (README: the one-line compile).
#include <prodeb/prodeb.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

namespace {
/// Copies an 8-bit grey buffer (`stride` bytes from one row to the next) into an Image in [0, 1].
prodeb::Image image_from_pixels(const std::uint8_t* pixels, std::size_t width, std::size_t height, std::size_t stride) {
    prodeb::Image img(height, width);  // rows first: Image(h, w); sizes print as WxH
    for (std::size_t y = 0; y < height; ++y)
        for (std::size_t x = 0; x < width; ++x) img(y, x) = pixels[y * stride + x] / 255.0f;
    return img;
}

/// Writes an Image in [0, 1] back into such a buffer (rounded to 8 bits).
void pixels_from_image(const prodeb::Image& img, std::uint8_t* pixels, std::size_t stride) {
    for (std::size_t y = 0; y < img.height(); ++y)
        for (std::size_t x = 0; x < img.width(); ++x) pixels[y * stride + x] = static_cast<std::uint8_t>(std::lround(img(y, x) * 255.0f));
}
}  // namespace

int main() {
    // Your pixels: 320x200 (WxH), rows padded to 384 bytes.
    const std::size_t width = 320, height = 200, stride = 384;
    std::vector<std::uint8_t> camera(stride * height), depth_pixels(stride * height);
    for (std::size_t y = 0; y < height; ++y)
        for (std::size_t x = 0; x < width; ++x) {
            camera[y * stride + x] = static_cast<std::uint8_t>(128 + 100 * std::sin(0.2 * double(x)) * std::cos(0.13 * double(y)));
            depth_pixels[y * stride + x] = static_cast<std::uint8_t>(60 + 150 * x / width);  // a plane tilted left to right
        }
    const prodeb::Image target = image_from_pixels(camera.data(), width, height, stride);
    const prodeb::Image depth = image_from_pixels(depth_pixels.data(), width, height, stride);

    // The scene's forward model from the depth map (in [0, 255] units, focus at its median), then
    // Zhang-Nayar's P against the scaled target T' = S*T.
    prodeb::Image depth255 = depth;
    for (std::size_t i = 0; i < depth255.size(); ++i) depth255[i] *= 255.0f;
    const prodeb::SceneParams params;
    const prodeb::ForwardModel F = prodeb::forward_model_from_depth(depth255, prodeb::median(depth255), params);
    const prodeb::Image ts = prodeb::scaled_target(target, params.target_scale);
    const prodeb::Image p = prodeb::zhang_nayar(ts, F).projector;

    std::vector<std::uint8_t> projector(stride * height);
    pixels_from_image(p, projector.data(), stride);
    const double before = prodeb::psnr(F.apply(ts), ts), after = prodeb::psnr(F.apply(p), ts);
    std::printf("%s image: PSNR of the projection against T' %.2f dB uncompensated, %.2f dB with Zhang-Nayar's P\n",
                prodeb::to_string(target.extent()).c_str(), before, after);
    return after > before ? 0 : 1;  // the compensation helps, or this example fails
}
