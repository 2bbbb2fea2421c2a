// SPDX-License-Identifier: MIT
// interop/opencv.hpp: views share memory, conversions agree with the file readers and writers
// (the same Rec. 601 luma, scaling and rounding), BGR order, ROIs, and clear errors.
#include "prodeb/interop/opencv.hpp"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <unistd.h>

namespace test_opencv {
using namespace prodeb;
using namespace prodeb::opencv;

// A w×h Mat of `type` whose samples all differ (a wrong channel, row or step shows).
cv::Mat pattern(int h, int w, int type) {
    cv::Mat m(h, w, type);
    const int c = m.channels();
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int k = 0; k < c; ++k) {
                const int v = (y * 31 + x * 7 + k * 101) % 256;
                switch (m.depth()) {
                    case CV_8U: m.ptr<std::uint8_t>(y)[x * c + k] = static_cast<std::uint8_t>(v); break;
                    case CV_16U: m.ptr<std::uint16_t>(y)[x * c + k] = static_cast<std::uint16_t>(v * 256 + k); break;  // < 65536
                    default: m.ptr<float>(y)[x * c + k] = static_cast<float>(v) / 255.0f; break;
                }
            }
    return m;
}

double sample(const cv::Mat& m, int y, int x, int k) {
    const int c = m.channels();
    switch (m.depth()) {
        case CV_8U: return m.ptr<std::uint8_t>(y)[x * c + k] / 255.0;
        case CV_16U: return m.ptr<std::uint16_t>(y)[x * c + k] / 65535.0;
        default: return m.ptr<float>(y)[x * c + k];
    }
}

TEST_CASE("mat_view shares the image's pixels for float, 8-bit and 16-bit images") {
    Image f(5, 7, 0.25f);
    cv::Mat vf = mat_view(f);
    CHECK(vf.type() == CV_32FC1);
    CHECK(vf.rows == 5);
    CHECK(vf.cols == 7);
    CHECK(reinterpret_cast<const float*>(vf.data) == f.data());
    vf.at<float>(3, 4) = 0.75f;  // writes go to the image
    CHECK(f(3, 4) == 0.75f);
    f(1, 2) = 0.5f;  // and back
    CHECK(vf.at<float>(1, 2) == 0.5f);

    BasicImage<std::uint8_t> b(3, 9, 17);
    cv::Mat vb = mat_view(b);
    CHECK(vb.type() == CV_8UC1);
    CHECK(vb.data == b.data());
    CHECK(vb.at<std::uint8_t>(2, 8) == 17);

    BasicImage<std::uint16_t> s(4, 2, 1000);
    cv::Mat vs = mat_view(s);
    CHECK(vs.type() == CV_16UC1);
    CHECK(reinterpret_cast<const std::uint16_t*>(vs.data) == s.data());
    CHECK(vs.at<std::uint16_t>(3, 1) == 1000);
}

TEST_CASE("bgr_plane_views are the planes in B, G, R order and cv::merge interleaves them") {
    RgbImage rgb{Image(2, 3, 0.1f), Image(2, 3, 0.2f), Image(2, 3, 0.3f)};
    auto v = bgr_plane_views(rgb);
    CHECK(reinterpret_cast<const float*>(v[0].data) == rgb[2].data());
    CHECK(reinterpret_cast<const float*>(v[2].data) == rgb[0].data());
    cv::Mat merged;
    cv::merge(v.data(), 3, merged);
    CHECK(merged.type() == CV_32FC3);
    CHECK(merged.at<cv::Vec3f>(1, 2)[0] == 0.3f);  // B
    CHECK(merged.at<cv::Vec3f>(1, 2)[2] == 0.1f);  // R
    // and rgb_from_mat reads the merged Mat back to the same planes
    const RgbImage back = rgb_from_mat(merged);
    for (std::size_t k = 0; k < 3; ++k) CHECK(back[k](1, 2) == rgb[k](1, 2));
    RgbImage odd{Image(2, 3), Image(2, 3), Image(3, 2)};
    CHECK_THROWS_AS(bgr_plane_views(odd), std::invalid_argument);
}

TEST_CASE("rgb_from_mat reads every depth and channel count in R, G, B order, scaled to [0,1]") {
    for (int depth : {CV_8U, CV_16U, CV_32F})
        for (int channels : {1, 3, 4}) {
            CAPTURE(depth);
            CAPTURE(channels);
            const cv::Mat m = pattern(6, 5, CV_MAKETYPE(depth, channels));
            const ImagePlanes p = planes_from_mat(m);
            CHECK(p.colour == (channels >= 3));
            REQUIRE(p.rgb[0].height() == 6);
            REQUIRE(p.rgb[0].width() == 5);
            const Image grey = image_from_mat(m);
            for (int y = 0; y < 6; ++y)
                for (int x = 0; x < 5; ++x) {
                    // OpenCV stores B, G, R(, A): plane R is channel 2
                    const double r = sample(m, y, x, channels >= 3 ? 2 : 0), g = sample(m, y, x, channels >= 3 ? 1 : 0), b = sample(m, y, x, 0);
                    CHECK(p.rgb[0](y, x) == doctest::Approx(r).epsilon(1e-6));
                    CHECK(p.rgb[1](y, x) == doctest::Approx(g).epsilon(1e-6));
                    CHECK(p.rgb[2](y, x) == doctest::Approx(b).epsilon(1e-6));
                    const double luma = channels >= 3 ? 0.299 * r + 0.587 * g + 0.114 * b : r;
                    CHECK(grey(y, x) == doctest::Approx(luma).epsilon(1e-6));
                }
        }
}

TEST_CASE("a region of interest (row step larger than the row) is read without its neighbours") {
    const cv::Mat big = pattern(20, 30, CV_8UC3);
    const cv::Mat roi = big(cv::Rect(7, 5, 11, 9));  // x, y, w, h
    REQUIRE(!roi.isContinuous());
    const RgbImage p = rgb_from_mat(roi);
    REQUIRE(p[0].height() == 9);
    REQUIRE(p[0].width() == 11);
    for (int y = 0; y < 9; ++y)
        for (int x = 0; x < 11; ++x) {
            CHECK(p[0](y, x) == doctest::Approx(sample(big, y + 5, x + 7, 2)));
            CHECK(p[2](y, x) == doctest::Approx(sample(big, y + 5, x + 7, 0)));
        }
}

TEST_CASE("reading a Mat agrees with reading the same picture from a file") {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("prodeb_test_opencv_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const cv::Mat m = pattern(13, 17, CV_8UC3);
    const std::string png = (dir / "p.png").string();
    REQUIRE(cv::imwrite(png, m));  // OpenCV writes its BGR Mat as an RGB file
    const RgbImage from_file = read_image_rgb(png);
    const RgbImage from_mat = rgb_from_mat(m);
    const Image grey_file = read_image(png), grey_mat = image_from_mat(m);
    for (std::size_t k = 0; k < 3; ++k)
        for (std::size_t i = 0; i < from_mat[k].size(); ++i) CHECK(from_mat[k][i] == from_file[k][i]);
    for (std::size_t i = 0; i < grey_mat.size(); ++i) CHECK(grey_mat[i] == grey_file[i]);
    // and the other way: mat_from_rgb + cv::imwrite gives the file prodeb writes, pixel for pixel
    const std::string png2 = (dir / "q.png").string();
    REQUIRE(cv::imwrite(png2, mat_from_rgb(from_mat)));
    const cv::Mat again = cv::imread(png2, cv::IMREAD_UNCHANGED);
    REQUIRE(again.type() == CV_8UC3);
    CHECK(cv::norm(again, m, cv::NORM_INF) == 0.0);
    std::filesystem::remove_all(dir);
}

TEST_CASE("mat_from_image and mat_from_rgb round to nearest, write B, G, R and refuse what a depth cannot hold") {
    Image g(2, 2);
    g(0, 0) = 0.0f;
    g(0, 1) = 1.0f;
    g(1, 0) = 0.5f;        // 127.5 → 128 (half up, as the PNG writer)
    g(1, 1) = 0.25f / 255;  // 0.25 → 0
    const cv::Mat m8 = mat_from_image(g);
    CHECK(m8.type() == CV_8UC1);
    CHECK(m8.at<std::uint8_t>(0, 1) == 255);
    CHECK(m8.at<std::uint8_t>(1, 0) == 128);
    CHECK(m8.at<std::uint8_t>(1, 1) == 0);
    const cv::Mat m16 = mat_from_image(g, CV_16U);
    CHECK(m16.at<std::uint16_t>(1, 0) == 32768);
    CHECK(m16.at<std::uint16_t>(0, 1) == 65535);
    const cv::Mat mf = mat_from_image(g, CV_32F);
    CHECK(mf.at<float>(1, 0) == 0.5f);

    RgbImage rgb{Image(1, 2, 1.0f), Image(1, 2, 0.0f), Image(1, 2, 0.0f)};  // pure red
    const cv::Mat bgr = mat_from_rgb(rgb);
    CHECK(bgr.type() == CV_8UC3);
    CHECK(bgr.at<cv::Vec3b>(0, 1)[2] == 255);  // R last
    CHECK(bgr.at<cv::Vec3b>(0, 1)[0] == 0);

    Image bad(2, 2, 0.5f);
    bad(1, 1) = 1.5f;
    CHECK_THROWS_WITH_AS(mat_from_image(bad), doctest::Contains("outside [0,1]"), std::domain_error);
    WriteOptions clamp;
    clamp.clamp = true;
    CHECK(mat_from_image(bad, CV_8U, clamp).at<std::uint8_t>(1, 1) == 255);
    CHECK(mat_from_image(bad, CV_32F).at<float>(1, 1) == 1.5f);  // float holds any finite value
    bad(0, 0) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_WITH_AS(mat_from_image(bad, CV_32F), doctest::Contains("NaN at row 0, column 0"), std::domain_error);
    CHECK_THROWS_WITH_AS(mat_from_image(g, CV_64F), doctest::Contains("CV_64F"), std::invalid_argument);
}

TEST_CASE("Mats prodeb cannot read are refused with the reason") {
    CHECK_THROWS_WITH_AS(image_from_mat(cv::Mat(), "frame 3"), doctest::Contains("prodeb: 'frame 3': the Mat is empty"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(image_from_mat(cv::Mat(4, 4, CV_64FC1, cv::Scalar(0))), doctest::Contains("CV_64F samples"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(image_from_mat(cv::Mat(4, 4, CV_8SC1, cv::Scalar(0))), doctest::Contains("CV_8S samples"), std::invalid_argument);
    CHECK_THROWS_WITH_AS(rgb_from_mat(cv::Mat(4, 4, CV_8UC2, cv::Scalar(0))), doctest::Contains("2 channels"), std::invalid_argument);
    const int sizes[3] = {2, 3, 4};
    CHECK_THROWS_WITH_AS(rgb_from_mat(cv::Mat(3, sizes, CV_8UC1, cv::Scalar(0))), doctest::Contains("3 dimensions"), std::invalid_argument);
    cv::Mat nan(2, 2, CV_32FC3, cv::Scalar(0, 0, 0));
    nan.at<cv::Vec3f>(1, 0)[1] = std::numeric_limits<float>::infinity();
    CHECK_THROWS_WITH_AS(rgb_from_mat(nan, "frame 7"), doctest::Contains("'frame 7': an infinite value at row 1, column 0"), std::domain_error);
    CHECK_THROWS_AS(image_from_mat(nan), std::domain_error);
}

}  // namespace test_opencv
