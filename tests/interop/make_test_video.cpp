// SPDX-License-Identifier: MIT
// Writes a short MJPEG .avi for the OpenCV example's test: the colour sample, panned.
//     make_test_video SAMPLE.png OUT.avi [FRAMES]
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s SAMPLE.png OUT.avi [FRAMES]\n", argv[0]);
        return 2;
    }
    const cv::Mat sample = cv::imread(argv[1], cv::IMREAD_COLOR);
    const int frames = argc > 3 ? std::stoi(argv[3]) : 6;
    const int w = 150, h = 90;  // not square, and not a multiple of 4: the network pads them
    if (sample.empty() || sample.cols < w + 2 * frames || sample.rows < h) {
        std::fprintf(stderr, "cannot use '%s' as the sample\n", argv[1]);
        return 1;
    }
    cv::VideoWriter out(argv[2], cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(w, h));
    if (!out.isOpened()) {
        std::fprintf(stderr, "cannot write '%s'\n", argv[2]);
        return 1;
    }
    for (int i = 0; i < frames; ++i) out.write(sample(cv::Rect(2 * i, 0, w, h)).clone());
    return 0;
}
