// SPDX-License-Identifier: MIT
// The walk through a JPEG's entropy-coded data (io/jpeg_entropy_check.hpp): files an encoder
// wrote (progressive with refinement scans, restart intervals, subsampling, partial MCUs) decode;
// files whose scans run out of data, or whose DC values leave int, are refused naming the scan,
// before stb_image decodes them (it would read past the data: fuzz finding 2, docs/robustness.md).
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace test_jpeg_entropy_check {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;

namespace {

using Bytes = std::vector<unsigned char>;

std::string sample(const std::string& name) { return std::string(PRODEB_TEST_DATA_DIR) + "/" + name; }

Bytes bytes_of_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    REQUIRE(f.good());
    return Bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

std::string error_of(const Bytes& b, const std::string& name) {
    try {
        (void)read_image_planes_from_memory(b, name);
    } catch (const std::runtime_error& e) {
        return e.what();
    }
    return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// Where each scan's entropy-coded data start and end (at the first marker other than RSTn).
std::vector<std::pair<std::size_t, std::size_t>> scan_data(const Bytes& b) {
    std::vector<std::pair<std::size_t, std::size_t>> scans;
    std::size_t pos = 2;
    while (pos + 3 < b.size()) {
        if (b[pos] != 0xff || b[pos + 1] == 0xff) {
            ++pos;
            continue;
        }
        const unsigned m = b[pos + 1];
        if (m == 0xd9) break;
        const std::size_t len = (std::size_t(b[pos + 2]) << 8) | b[pos + 3];
        pos += 2 + len;
        if (m != 0xda) continue;
        std::size_t end = pos;
        while (end + 1 < b.size() && !(b[end] == 0xff && b[end + 1] != 0 && b[end + 1] != 0xff && (b[end + 1] < 0xd0 || b[end + 1] > 0xd7))) ++end;
        scans.emplace_back(pos, end);
        pos = end;
    }
    return scans;
}

/// A greyscale baseline JPEG of `blocks_x` x `blocks_y` blocks whose every block is a DC difference
/// of +32767 (category 15, which stb accepts) and an end of block, quantised by `dc_quant`: the DC
/// value of block k is 32767 k, times dc_quant.
Bytes dc_ramp_jpeg(unsigned blocks_x, unsigned blocks_y, unsigned dc_quant) {
    Bytes b = {0xff, 0xd8};
    auto segment = [&](unsigned marker, const Bytes& payload) {
        const std::size_t len = payload.size() + 2;
        for (const std::size_t v : {std::size_t(0xff), std::size_t(marker), len >> 8, len & 0xff}) b.push_back(static_cast<unsigned char>(v));
        for (const unsigned char v : payload) b.push_back(v);  // (not insert: GCC 12's -Warray-bounds misfires on it at -O2)
    };
    Bytes dqt = {0x10, static_cast<unsigned char>(dc_quant >> 8), static_cast<unsigned char>(dc_quant)};  // 16-bit table 0
    for (int i = 1; i < 64; ++i) dqt.insert(dqt.end(), {0, 1});
    segment(0xdb, dqt);
    const unsigned w = 8 * blocks_x, h = 8 * blocks_y;
    segment(0xc0, {8, static_cast<unsigned char>(h >> 8), static_cast<unsigned char>(h), static_cast<unsigned char>(w >> 8),
                   static_cast<unsigned char>(w), 1, 1, 0x11, 0});
    Bytes one_code(16, 0);
    one_code[0] = 1;  // one code of one bit: "0"
    Bytes dht = {0x00};
    dht.insert(dht.end(), one_code.begin(), one_code.end());
    dht.push_back(15);  // DC: category 15
    dht.push_back(0x10);
    dht.insert(dht.end(), one_code.begin(), one_code.end());
    dht.push_back(0x00);  // AC: end of block
    segment(0xc4, dht);
    segment(0xda, {1, 1, 0x00, 0, 63, 0});
    std::vector<bool> bits;
    for (unsigned k = 0; k < blocks_x * blocks_y; ++k) {
        bits.push_back(false);
        bits.insert(bits.end(), 15, true);
        bits.push_back(false);
    }
    while (bits.size() % 8) bits.push_back(true);
    for (std::size_t i = 0; i < bits.size(); i += 8) {
        unsigned v = 0;
        for (std::size_t j = 0; j < 8; ++j) v = v << 1 | unsigned(bits[i + j]);
        b.push_back(static_cast<unsigned char>(v));
        if (v == 0xff) b.push_back(0);  // byte stuffing
    }
    b.insert(b.end(), {0xff, 0xd9});
    return b;
}

double mean_abs_diff(const Image& a, const Image& b) {
    REQUIRE(a.height() == b.height());
    REQUIRE(a.width() == b.width());
    double s = 0;
    for (std::size_t i = 0; i < a.size(); ++i) s += std::abs(double(a[i]) - double(b[i]));
    return s / double(a.size());
}

const char* const samples[] = {"jpeg/progressive_refine_restart.jpg", "jpeg/grey_progressive.jpg", "jpeg/baseline_restart.jpg"};

}  // namespace

TEST_CASE("JPEG entropy walk: progressive, refinement, restart and subsampled files an encoder wrote decode like their source") {
    const RgbImage source = read_image_rgb(sample("jpeg/source.png"));
    const Image grey_source = read_image(sample("jpeg/source.png"));
    for (const char* name : samples) {
        CAPTURE(name);
        const Bytes b = bytes_of_file(sample(name));
        CHECK_NOTHROW(io_detail::check_jpeg_entropy(b, name));
        CHECK(scan_data(b).size() >= (contains(name, "baseline") ? 1u : 3u));
        if (contains(name, "grey")) {
            CHECK(mean_abs_diff(read_image(sample(name)), grey_source) < 0.03);
        } else {
            const RgbImage rgb = read_image_rgb(sample(name));
            for (std::size_t c = 0; c < 3; ++c) CHECK(mean_abs_diff(rgb[c], source[c]) < 0.03);
        }
    }
}

TEST_CASE("JPEG entropy walk: a scan cut short by one byte or by half is refused, naming that scan") {
    for (const char* name : samples) {
        const Bytes b = bytes_of_file(sample(name));
        const auto scans = scan_data(b);
        for (std::size_t k = 0; k < scans.size(); ++k) {
            const auto [start, end] = scans[k];
            for (const std::size_t cut : {std::size_t(1), (end - start) / 2}) {
                CAPTURE(name);
                CAPTURE(k);
                CAPTURE(cut);
                Bytes shorter(b.begin(), b.begin() + std::ptrdiff_t(end - cut));
                shorter.insert(shorter.end(), b.begin() + std::ptrdiff_t(end), b.end());
                const std::string msg = error_of(shorter, "cut.jpg");
                CAPTURE(msg);
                CHECK(contains(msg, "'cut.jpg': corrupt JPEG: scan " + std::to_string(k + 1) + ": "));
            }
        }
    }
}

TEST_CASE("fuzz finding 2: a JPEG scan whose data run out is refused before stb_image reads past them") {
    // Found by fuzz_image_decode: Debian's stb_image 2.27 decodes this scan on into zero bits
    // after its data; its bit count goes negative and its bit reader shifts a 32-bit value by 32
    // (stb_image.h:2065, undefined behaviour UBSan reported). check_jpeg_entropy refuses it first.
    const std::string path = sample("fuzz_findings/stb_jpeg_shift_ubsan.jpg");
    const Bytes b = bytes_of_file(path);
    const std::string msg = error_of(b, "finding.jpg");
    CHECK(contains(msg, "'finding.jpg': corrupt JPEG: scan 1: its entropy-coded data end before its blocks do"));
    CHECK_THROWS_WITH_AS(read_image(path), doctest::Contains("stb_jpeg_shift_ubsan.jpg"), std::runtime_error);
}

TEST_CASE("JPEG entropy walk: DC values stb would compute past int are refused; the same file with small values decodes") {
    // stb_image 2.27 computes the DC value times its quantiser, and the running DC sum, in int.
    CHECK(read_image_from_memory(dc_ramp_jpeg(2, 1, 2)).size() == 8 * 16);  // 65534 * 2: fits
    CHECK(contains(error_of(dc_ramp_jpeg(2, 1, 65535), "q.jpg"), "'q.jpg': corrupt JPEG: scan 1: its DC values leave the integer range"));
    // 65 538 blocks of +32767 pass 2^31 with a quantiser of 1.
    CHECK(read_image_from_memory(dc_ramp_jpeg(512, 128, 1)).size() == 4096 * 1024);
    CHECK(contains(error_of(dc_ramp_jpeg(520, 127, 1), "sum.jpg"), "scan 1: its DC values leave the integer range"));
}

}  // namespace test_jpeg_entropy_check
