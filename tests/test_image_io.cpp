// SPDX-License-Identifier: MIT
// Image I/O (docs/design.md §7): formats in and out, exact value mappings, strict headers, and
// robustness against truncated and corrupted files. All files live in a fresh temporary
// directory; samples are generated here (stb_image_write for JPEG/BMP/PNG, hand-made bytes
// for PGM/PPM/PFM and 16-bit PNG).
#include <doctest/doctest.h>
#include "prodeb/prodeb.hpp"
#include "image_test_helpers.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace test_image_io {  // one namespace per file: the suite is built as a unity build

using test_helpers::max_abs_diff;

using namespace prodeb;
namespace fs = std::filesystem;

namespace {

using Bytes = std::vector<unsigned char>;

// A fresh directory under the system temporary directory, removed afterwards.
struct TempDir {
    fs::path path;
    TempDir() {
        std::random_device rd;
        for (int i = 0; i < 100; ++i) {
            fs::path p = fs::temp_directory_path() / ("prodeb_test_image_io_" + std::to_string(rd()) + "_" + std::to_string(i));
            if (fs::create_directory(p)) {
                path = p;
                return;
            }
        }
        throw std::runtime_error("cannot create a temporary directory");
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    std::string file(const std::string& name) const { return (path / name).string(); }
    std::set<std::string> listing() const {
        std::set<std::string> names;
        for (const auto& e : fs::directory_iterator(path)) names.insert(e.path().filename().string());
        return names;
    }
};

Bytes bytes_of(const std::string& s) { return Bytes(s.begin(), s.end()); }
Bytes operator+(Bytes a, const Bytes& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

void save(const std::string& path, const Bytes& b) {
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}
Bytes load(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return Bytes(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// stb_image_write encoders into memory.
void append_sink(void* ctx, void* data, int size) {
    auto* out = static_cast<Bytes*>(ctx);
    const auto* p = static_cast<const unsigned char*>(data);
    out->insert(out->end(), p, p + size);
}
Bytes stb_png(int w, int h, int comp, const Bytes& px) {
    Bytes out;
    REQUIRE(stbi_write_png_to_func(append_sink, &out, w, h, comp, px.data(), w * comp));
    return out;
}
Bytes stb_jpg(int w, int h, int comp, const Bytes& px, int quality) {
    Bytes out;
    REQUIRE(stbi_write_jpg_to_func(append_sink, &out, w, h, comp, px.data(), quality));
    return out;
}
Bytes stb_bmp(int w, int h, int comp, const Bytes& px) {
    Bytes out;
    REQUIRE(stbi_write_bmp_to_func(append_sink, &out, w, h, comp, px.data()));
    return out;
}

// Reference CRC-32 and Adler-32, bit by bit (independent of the library's table version).
std::uint32_t ref_crc32(const unsigned char* p, std::size_t n) {
    std::uint32_t c = 0xffffffffu;
    for (std::size_t i = 0; i < n; ++i) {
        c ^= p[i];
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return ~c;
}
void put_be32(Bytes& b, std::uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<unsigned char>(v >> s));
}
void png_chunk(Bytes& out, const char* type, const Bytes& data) {
    put_be32(out, static_cast<std::uint32_t>(data.size()));
    const std::size_t start = out.size();
    out.insert(out.end(), type, type + 4);
    out.insert(out.end(), data.begin(), data.end());
    put_be32(out, ref_crc32(out.data() + start, out.size() - start));
}
// 16-bit PNG (colour type 0 or 2), zlib with stored blocks: no compressor needed.
Bytes png16(std::uint32_t w, std::uint32_t h, int channels, const std::vector<std::uint16_t>& v) {
    Bytes raw;
    for (std::uint32_t y = 0; y < h; ++y) {
        raw.push_back(0);  // filter: none
        for (std::uint32_t i = 0; i < w * static_cast<std::uint32_t>(channels); ++i) {
            const std::uint16_t s = v[y * w * static_cast<std::uint32_t>(channels) + i];
            raw.push_back(static_cast<unsigned char>(s >> 8));
            raw.push_back(static_cast<unsigned char>(s & 0xff));
        }
    }
    Bytes z = {0x78, 0x01};
    for (std::size_t pos = 0; pos < raw.size();) {
        const std::size_t n = std::min<std::size_t>(65535, raw.size() - pos);
        z.push_back(pos + n == raw.size() ? 1 : 0);
        z.push_back(static_cast<unsigned char>(n & 0xff));
        z.push_back(static_cast<unsigned char>(n >> 8));
        z.push_back(static_cast<unsigned char>(~n & 0xff));
        z.push_back(static_cast<unsigned char>((~n >> 8) & 0xff));
        z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos), raw.begin() + static_cast<std::ptrdiff_t>(pos + n));
        pos += n;
    }
    std::uint32_t a = 1, b = 0;
    for (unsigned char c : raw) {
        a = (a + c) % 65521;
        b = (b + a) % 65521;
    }
    put_be32(z, (b << 16) | a);
    Bytes out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    Bytes ihdr;
    put_be32(ihdr, w);
    put_be32(ihdr, h);
    ihdr.insert(ihdr.end(), {16, static_cast<unsigned char>(channels == 1 ? 0 : 2), 0, 0, 0});
    png_chunk(out, "IHDR", ihdr);
    png_chunk(out, "IDAT", z);
    png_chunk(out, "IEND", {});
    return out;
}
// Recomputes the CRC of every complete chunk (so a corrupted PNG reaches the decoder).
void fix_png_crcs(Bytes& b) {
    std::size_t pos = 8;
    while (pos + 12 <= b.size()) {
        const std::uint32_t len = (std::uint32_t(b[pos]) << 24) | (std::uint32_t(b[pos + 1]) << 16) | (std::uint32_t(b[pos + 2]) << 8) | b[pos + 3];
        if (len > b.size() - pos - 12) return;
        const std::uint32_t c = ref_crc32(&b[pos + 4], len + 4);
        for (int k = 0; k < 4; ++k) b[pos + 8 + len + static_cast<std::size_t>(k)] = static_cast<unsigned char>(c >> (24 - 8 * k));
        pos += 12 + len;
    }
}

Bytes pnm_header(const char* magic, int w, int h, int maxval) {
    return bytes_of(std::string(magic) + "\n" + std::to_string(w) + " " + std::to_string(h) + "\n" + std::to_string(maxval) + "\n");
}
void put_f32(Bytes& b, float v, bool little) {
    unsigned char p[4];
    std::uint32_t u;
    std::memcpy(&u, &v, 4);
    for (int k = 0; k < 4; ++k) p[k] = static_cast<unsigned char>(u >> (8 * k));  // little-endian
    if (!little) std::reverse(p, p + 4);
    b.insert(b.end(), p, p + 4);
}

// Deterministic test pattern: smooth gradients plus a little texture, values 0..255.
Bytes pattern8(int w, int h, int comp) {
    Bytes px(static_cast<std::size_t>(w * h * comp));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < comp; ++c)
                px[static_cast<std::size_t>((y * w + x) * comp + c)] =
                    static_cast<unsigned char>((x * 255 / std::max(1, w - 1) * (c + 1) + y * 255 / std::max(1, h - 1) * (3 - c) / 3 + (x ^ y) * 3) % 256);
    return px;
}

double luma_ref(double r, double g, double b) { return 0.299 * r + 0.587 * g + 0.114 * b; }

Image random_image(std::size_t h, std::size_t w, std::uint32_t seed, float lo = 0.0f, float hi = 1.0f) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(lo, hi);
    Image img(h, w);
    for (std::size_t i = 0; i < img.size(); ++i) img[i] = u(rng);
    return img;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The message of the std::runtime_error `f` throws ("" if it throws nothing or something else).
template <class F>
std::string runtime_error_of(F&& f) {
    try {
        f();
    } catch (const std::runtime_error& e) {
        return e.what();
    } catch (...) {
        return "";
    }
    return "";
}

// Small samples of every readable format (16x12 pixels unless noted).
struct Sample {
    std::string name;
    Bytes bytes;
    bool is_png = false;
};
std::vector<Sample> samples() {
    const int w = 16, h = 12;
    std::vector<Sample> s;
    s.push_back({"png-grey", stb_png(w, h, 1, pattern8(w, h, 1)), true});
    s.push_back({"png-grey-alpha", stb_png(w, h, 2, pattern8(w, h, 2)), true});
    s.push_back({"png-rgb", stb_png(w, h, 3, pattern8(w, h, 3)), true});
    s.push_back({"png-rgba", stb_png(w, h, 4, pattern8(w, h, 4)), true});
    std::vector<std::uint16_t> v16(static_cast<std::size_t>(w * h * 3));
    for (std::size_t i = 0; i < v16.size(); ++i) v16[i] = static_cast<std::uint16_t>(i * 2749u);
    s.push_back({"png16-grey", png16(w, h, 1, v16), true});
    s.push_back({"png16-rgb", png16(w, h, 3, v16), true});
    s.push_back({"jpeg-q90", stb_jpg(w, h, 3, pattern8(w, h, 3), 90)});  // 4:2:0 chroma
    s.push_back({"jpeg-q95", stb_jpg(w, h, 3, pattern8(w, h, 3), 95)});  // no subsampling
    s.push_back({"bmp-24", stb_bmp(w, h, 3, pattern8(w, h, 3))});         // 16·3 bytes per row: no padding
    s.push_back({"bmp-32", stb_bmp(w, h, 4, pattern8(w, h, 4))});
    Bytes p = pattern8(w, h, 3);
    s.push_back({"pgm8", pnm_header("P5", w, h, 255) + Bytes(p.begin(), p.begin() + w * h)});
    s.push_back({"ppm8", pnm_header("P6", w, h, 255) + p});
    s.push_back({"pgm8-maxval200", pnm_header("P5", w, h, 200) + [&] {
                     Bytes q(p.begin(), p.begin() + w * h);
                     for (auto& c : q) c = static_cast<unsigned char>(c % 201);
                     return q;
                 }()});
    Bytes d16;
    for (int i = 0; i < w * h * 3; ++i) d16.insert(d16.end(), {static_cast<unsigned char>(v16[std::size_t(i)] >> 8), static_cast<unsigned char>(v16[std::size_t(i)])});
    s.push_back({"pgm16", pnm_header("P5", w, h, 65535) + Bytes(d16.begin(), d16.begin() + w * h * 2)});
    s.push_back({"ppm16", pnm_header("P6", w, h, 65535) + d16});
    for (bool little : {true, false}) {
        for (int ch : {1, 3}) {
            Bytes b = bytes_of(std::string(ch == 1 ? "Pf" : "PF") + "\n16 12\n" + (little ? "-1.0" : "1.0") + "\n");
            for (int i = 0; i < w * h * ch; ++i) put_f32(b, static_cast<float>(i) * 0.01f - 0.5f, little);
            s.push_back({std::string(ch == 1 ? "pfm-grey" : "pfm-rgb") + (little ? "-le" : "-be"), b});
        }
    }
    return s;
}

// Either throws std::runtime_error / std::domain_error, or returns a sane image. Returns
// whether it decoded.
bool check_survives(const Bytes& b, const std::string& what, bool float_format) {
    try {
        const Image img = read_image_from_memory(b, what);
        bool sane = img.height() > 0 && img.width() > 0 && img.size() <= ReadOptions{}.max_pixels;
        for (std::size_t i = 0; i < img.size(); ++i)
            sane = sane && std::isfinite(img[i]) && (float_format || (img[i] >= 0.0f && img[i] <= 1.0f));
        if (!sane) FAIL(what << ": decoded an invalid image");
        return true;
    } catch (const std::runtime_error&) {
    } catch (const std::domain_error&) {
        if (!float_format) FAIL(what << ": domain_error from an integer format");  // only PFM holds NaN/Inf
    } catch (const std::exception& e) {
        FAIL(what << ": unexpected exception " << e.what());
    }
    return false;
}

}  // namespace

// ---- round trips -------------------------------------------------------------------------

TEST_CASE("image_io: png/pgm/pfm round trips (png within 0.5/255, pgm within 0.5/65535, pfm exact)") {
    TempDir dir;
    const Image img = random_image(23, 37, 1);
    write_image(dir.file("a.png"), img);
    write_image(dir.file("a.pgm"), img);
    write_image(dir.file("a.pfm"), img);
    const float tol_png = 0.5f / 255 + 1e-7f, tol_pgm = 0.5f / 65535 + 1e-7f;
    CHECK(max_abs_diff(read_image(dir.file("a.png")), img) <= tol_png);
    CHECK(max_abs_diff(read_image(dir.file("a.pgm")), img) <= tol_pgm);
    CHECK(max_abs_diff(read_image(dir.file("a.pfm")), img) == 0.0f);

    // Values on the format's grid come back exactly.
    Image grid(3, 86);
    for (std::size_t i = 0; i < grid.size(); ++i) grid[i] = static_cast<float>(double(i % 256) / 255.0);
    write_image(dir.file("g.png"), grid);
    write_image(dir.file("g.pgm"), grid);
    CHECK(max_abs_diff(read_image(dir.file("g.png")), grid) == 0.0f);
    CHECK(max_abs_diff(read_image(dir.file("g.pgm")), grid) <= tol_pgm);

    // PFM keeps any finite float: negative, > 1, tiny, huge.
    Image wide(2, 3);
    const float vals[6] = {-3.5f, 1e30f, 1e-40f, 255.0f, -0.0f, 0.1f};
    for (std::size_t i = 0; i < 6; ++i) wide[i] = vals[i];
    write_image(dir.file("w.pfm"), wide);
    const Image back = read_image(dir.file("w.pfm"));
    for (std::size_t i = 0; i < 6; ++i) CHECK(std::memcmp(&back[i], &vals[i], 4) == 0);

    // Upper-case extensions are accepted.
    write_image(dir.file("u.PNG"), grid);
    CHECK(max_abs_diff(read_image(dir.file("u.PNG")), grid) == 0.0f);
}

TEST_CASE("image_io: rgb round trips (png 8-bit, ppm 16-bit, pfm) and grey files as three planes") {
    TempDir dir;
    const RgbImage rgb = {random_image(9, 14, 2), random_image(9, 14, 3), random_image(9, 14, 4)};
    write_image_rgb(dir.file("c.png"), rgb);
    write_image_rgb(dir.file("c.ppm"), rgb);
    write_image_rgb(dir.file("c.pfm"), rgb);
    const RgbImage a = read_image_rgb(dir.file("c.png")), b = read_image_rgb(dir.file("c.ppm")), c = read_image_rgb(dir.file("c.pfm"));
    for (int k = 0; k < 3; ++k) {
        CHECK(max_abs_diff(a[k], rgb[k]) <= 0.5f / 255 + 1e-7f);
        CHECK(max_abs_diff(b[k], rgb[k]) <= 0.5f / 65535 + 1e-7f);
        CHECK(max_abs_diff(c[k], rgb[k]) == 0.0f);
    }
    // read_image of the colour file is its luma.
    const Image y = read_image(dir.file("c.pfm"));
    for (std::size_t i = 0; i < y.size(); ++i) CHECK(y[i] == doctest::Approx(luma_ref(rgb[0][i], rgb[1][i], rgb[2][i])).epsilon(1e-6));

    const Image grey = random_image(5, 6, 5);
    write_image(dir.file("g.pgm"), grey);
    const RgbImage g3 = read_image_rgb(dir.file("g.pgm"));
    CHECK(max_abs_diff(g3[0], g3[1]) == 0.0f);
    CHECK(max_abs_diff(g3[0], g3[2]) == 0.0f);
    CHECK(max_abs_diff(g3[0], read_image(dir.file("g.pgm"))) == 0.0f);
}

TEST_CASE("image_io: written pgm and pfm have the standard layout") {
    Image img(2, 3);
    for (std::size_t i = 0; i < 6; ++i) img[i] = static_cast<float>(i) / 5.0f;  // 0, .2, .4 / .6, .8, 1
    const Bytes pgm = encode_image(img, OutputFormat::pnm16);
    const Bytes hdr = bytes_of("P5\n3 2\n65535\n");
    REQUIRE(pgm.size() == hdr.size() + 12);
    CHECK(std::equal(hdr.begin(), hdr.end(), pgm.begin()));
    for (std::size_t i = 0; i < 6; ++i) {
        const unsigned v = (unsigned(pgm[hdr.size() + 2 * i]) << 8) | pgm[hdr.size() + 2 * i + 1];  // big-endian
        CHECK(v == static_cast<unsigned>(std::lround(double(img[i]) * 65535)));
    }
    const Bytes pfm = encode_image(img, OutputFormat::pfm);
    const Bytes phdr = bytes_of("Pf\n3 2\n-1\n");
    REQUIRE(pfm.size() == phdr.size() + 24);
    CHECK(std::equal(phdr.begin(), phdr.end(), pfm.begin()));
    for (std::size_t k = 0; k < 6; ++k) {
        // Stored row 0 is the bottom image row; samples little-endian.
        const std::size_t y = 1 - k / 3, x = k % 3;
        Bytes expect;
        put_f32(expect, img(y, x), true);
        CHECK(std::equal(expect.begin(), expect.end(), pfm.begin() + static_cast<std::ptrdiff_t>(phdr.size() + 4 * k)));
    }
}

// ---- reading each format -----------------------------------------------------------------

TEST_CASE("image_io: 8- and 16-bit PGM, PPM colour to Rec. 601 luma") {
    // 8-bit, any maxval: value / maxval.
    const Image a = read_image_from_memory(pnm_header("P5", 4, 1, 255) + Bytes{0, 1, 128, 255});
    CHECK(a(0, 0) == 0.0f);
    CHECK(a(0, 1) == static_cast<float>(1.0 / 255));
    CHECK(a(0, 2) == static_cast<float>(128.0 / 255));
    CHECK(a(0, 3) == 1.0f);
    const Image m = read_image_from_memory(pnm_header("P5", 2, 1, 100) + Bytes{50, 100});
    CHECK(m(0, 0) == 0.5f);
    CHECK(m(0, 1) == 1.0f);
    // 16-bit is big-endian.
    const Image b = read_image_from_memory(pnm_header("P5", 3, 1, 65535) + Bytes{0x01, 0x02, 0xff, 0xff, 0x00, 0x00});
    CHECK(b(0, 0) == static_cast<float>(258.0 / 65535));
    CHECK(b(0, 1) == 1.0f);
    CHECK(b(0, 2) == 0.0f);
    const Image b2 = read_image_from_memory(pnm_header("P5", 1, 2, 1000) + Bytes{0x03, 0xe8, 0x01, 0xf4});
    CHECK(b2(0, 0) == 1.0f);
    CHECK(b2(1, 0) == 0.5f);

    // PPM: 2x2 colour, luma = 0.299 R + 0.587 G + 0.114 B; grey pixels stay exact.
    const Bytes rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 77, 77, 77};
    const Image c = read_image_from_memory(pnm_header("P6", 2, 2, 255) + rgb);
    CHECK(c(0, 0) == doctest::Approx(0.299).epsilon(1e-6));
    CHECK(c(0, 1) == doctest::Approx(0.587).epsilon(1e-6));
    CHECK(c(1, 0) == doctest::Approx(0.114).epsilon(1e-6));
    CHECK(c(1, 1) == static_cast<float>(77.0 / 255));
    const RgbImage planes = read_image_rgb_from_memory(pnm_header("P6", 2, 2, 255) + rgb);
    CHECK(planes[0](0, 0) == 1.0f);
    CHECK(planes[1](0, 0) == 0.0f);
    CHECK(planes[1](0, 1) == 1.0f);
    CHECK(planes[2](1, 0) == 1.0f);
    // 16-bit PPM.
    const Image d = read_image_from_memory(pnm_header("P6", 1, 1, 65535) + Bytes{0x80, 0x00, 0x40, 0x00, 0xff, 0xff});
    CHECK(d(0, 0) == doctest::Approx(luma_ref(32768.0 / 65535, 16384.0 / 65535, 1.0)).epsilon(1e-6));
}

TEST_CASE("image_io: PGM header rules (whitespace, comments, one delimiter byte)") {
    // Comments anywhere a separator may be, tabs and CRLF, comment right after maxval.
    const Image a = read_image_from_memory(bytes_of("P5#c\n# a comment\n2\t#w\n1\r\n255#end\n") + Bytes{10, 20});
    CHECK(a(0, 0) == static_cast<float>(10.0 / 255));
    CHECK(a(0, 1) == static_cast<float>(20.0 / 255));
    // Exactly one whitespace byte ends the header: the raster may start with whitespace bytes.
    const Image b = read_image_from_memory(bytes_of("P5 2 1 255\n") + Bytes{'\n', ' '});
    CHECK(b(0, 0) == static_cast<float>(10.0 / 255));
    CHECK(b(0, 1) == static_cast<float>(32.0 / 255));
    // Bytes after the first image are ignored (Netpbm allows several images in one file).
    CHECK(read_image_from_memory(bytes_of("P5 1 1 255\n") + Bytes{7, 'P', '5'})(0, 0) == static_cast<float>(7.0 / 255));

    const std::pair<const char*, const char*> bad[] = {
        {"P52 1 255\n\x01\x01", "whitespace"}, {"P5 -2 1 255\n\x01\x01", "decimal"}, {"P5 2x 1 255\n\x01\x01", "whitespace"},
        {"P5 2 1 0\n\x01\x01", "maxval"},      {"P5 2 1 65536\n\x01\x01\x01\x01", "maxval"}, {"P5 0 1 255\n", "zero size"},
        {"P5 2 1 255", "truncated"},           {"P5 2 1 255\n\x01", "truncated"},     {"P5 2 1 255x\x01\x01", "whitespace"},
        {"P5 2 1 100\n\x01\x65", "exceeds maxval"}, {"P2 2 1 255\n1 1\n", "P2"},        {"P7\nWIDTH 1\n", "P7"},
        {"P5 99999999999 1 255\n", "absurd"},
    };
    for (const auto& entry : bad) {  // (no structured bindings: clang 14 cannot capture them)
        const char* text = entry.first;
        const char* problem = entry.second;
        const std::string msg = runtime_error_of([&] { read_image_from_memory(bytes_of(std::string(text, std::strlen(text))), "hdr.pgm"); });
        CAPTURE(text);
        CHECK(contains(msg, "prodeb: 'hdr.pgm'"));
        CHECK(contains(msg, problem));
    }
    // A zero byte inside the raster is data, not a terminator.
    CHECK(read_image_from_memory(bytes_of("P5 2 1 255\n") + Bytes{0, 0})(0, 1) == 0.0f);
}

TEST_CASE("image_io: PFM byte order, bottom-to-top rows, header rules") {
    // 2 wide, 3 high; stored rows bottom first: stored row r holds values 10r, 10r+1.
    for (const char* scale : {"-1.0", "1.0", "-0.5e+1", "+2", "3.", ".25"}) {
        const bool little = scale[0] == '-';
        Bytes b = bytes_of(std::string("Pf\n2 3\n") + scale + "\n");
        for (int r = 0; r < 3; ++r)
            for (int x = 0; x < 2; ++x) put_f32(b, static_cast<float>(10 * r + x) + 0.5f, little);
        const Image img = read_image_from_memory(b);
        CAPTURE(scale);
        REQUIRE(img.height() == 3);
        REQUIRE(img.width() == 2);
        for (std::size_t y = 0; y < 3; ++y)
            for (std::size_t x = 0; x < 2; ++x) CHECK(img(y, x) == static_cast<float>(10 * (2 - int(y)) + int(x)) + 0.5f);
    }
    // PF colour: luma; planes as stored.
    Bytes c = bytes_of("PF 1 1 -1\n");
    put_f32(c, 2.0f, true);
    put_f32(c, 0.5f, true);
    put_f32(c, -1.0f, true);
    CHECK(read_image_from_memory(c)(0, 0) == doctest::Approx(luma_ref(2.0, 0.5, -1.0)).epsilon(1e-6));
    const RgbImage p = read_image_rgb_from_memory(c);
    CHECK(p[0](0, 0) == 2.0f);
    CHECK(p[1](0, 0) == 0.5f);
    CHECK(p[2](0, 0) == -1.0f);

    Bytes one = bytes_of("Pf\n1 1\n-1\n");
    put_f32(one, 0.25f, true);
    const std::pair<Bytes, const char*> bad[] = {
        {bytes_of("Pf\n1 1\n0.0\n") + Bytes{0, 0, 0, 0}, "zero"},
        {bytes_of("Pf\n1 1\n-1.0") + Bytes{0, 0, 0, 0}, "whitespace"},
        {bytes_of("Pf\n1 1\n-x\n") + Bytes{0, 0, 0, 0}, "scale"},
        {bytes_of("Pf\n1 1\n1e\n") + Bytes{0, 0, 0, 0}, "exponent"},
        {bytes_of("Pf\n# c\n1 1\n-1\n") + Bytes{0, 0, 0, 0}, "decimal"},
        {one + Bytes{0}, "bytes after"},
        {bytes_of("Pf\n2 1\n-1\n") + Bytes{0, 0, 0, 0}, "truncated"},
        {bytes_of("Pf\n0 1\n-1\n"), "zero size"},
        {bytes_of("Pf1 1\n-1\n") + Bytes{0, 0, 0, 0}, "whitespace"},
        // Absurd scales: beyond float32, underflowing it, or far longer than any writer's.
        {bytes_of("Pf\n1 1\n1e39\n") + Bytes{0, 0, 0, 0}, "not a finite, non-zero float32"},
        {bytes_of("Pf\n1 1\n-1e-50\n") + Bytes{0, 0, 0, 0}, "not a finite, non-zero float32"},
        {bytes_of("Pf\n1 1\n-1" + std::string(400, '0') + "\n") + Bytes{0, 0, 0, 0}, "characters long"},
    };
    for (const auto& entry : bad) {
        const Bytes& bytes = entry.first;
        const char* problem = entry.second;
        const std::string msg = runtime_error_of([&] { read_image_from_memory(bytes, "x.pfm"); });
        CAPTURE(std::string(bytes.begin(), bytes.end()));
        CHECK(contains(msg, "prodeb: 'x.pfm'"));
        CHECK(contains(msg, problem));
    }
    CHECK(read_image_from_memory(one)(0, 0) == 0.25f);
    // Non-finite samples are data errors.
    for (float v : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()}) {
        Bytes n = bytes_of("Pf\n1 1\n-1\n");
        put_f32(n, v, true);
        CHECK_THROWS_AS(read_image_from_memory(n), std::domain_error);
        CHECK_THROWS_AS(read_depth_from_memory(n), std::domain_error);
        CHECK_THROWS_AS(read_image_rgb_from_memory(n), std::domain_error);
    }
}

TEST_CASE("image_io: PNG grey, grey+alpha, RGB(A), 16-bit; alpha ignored") {
    const int w = 16, h = 12;
    for (int comp : {1, 2, 3, 4}) {
        const Bytes px = pattern8(w, h, comp);
        const Image img = read_image_from_memory(stb_png(w, h, comp, px));
        const RgbImage rgb = read_image_rgb_from_memory(stb_png(w, h, comp, px));
        REQUIRE(img.height() == std::size_t(h));
        REQUIRE(img.width() == std::size_t(w));
        CAPTURE(comp);
        for (std::size_t i = 0; i < img.size(); ++i) {
            const unsigned char* p = &px[i * std::size_t(comp)];
            const double expect = comp < 3 ? p[0] / 255.0 : luma_ref(p[0], p[1], p[2]) / 255.0;
            REQUIRE(img[i] == doctest::Approx(expect).epsilon(1e-6));
            for (int k = 0; k < 3; ++k) REQUIRE(rgb[std::size_t(k)][i] == static_cast<float>(p[comp < 3 ? 0 : k] / 255.0));
        }
    }
    std::vector<std::uint16_t> v = {0, 1, 258, 32768, 65535, 12345};
    const Image g = read_image_from_memory(png16(3, 2, 1, v));
    for (std::size_t i = 0; i < 6; ++i) CHECK(g[i] == static_cast<float>(v[i] / 65535.0));
    const Image c = read_image_from_memory(png16(2, 1, 3, v));
    CHECK(c(0, 0) == doctest::Approx(luma_ref(0, 1, 258) / 65535).epsilon(1e-6));
    CHECK(c(0, 1) == doctest::Approx(luma_ref(32768, 65535, 12345) / 65535).epsilon(1e-6));
}

TEST_CASE("image_io: JPEG (stb_image_write, lossy: within 0.06 of the source, mean within 0.01) and BMP (exact)") {
    const int w = 32, h = 24;
    Bytes px(std::size_t(w * h * 3));
    for (int y = 0; y < h; ++y)  // smooth colour ramps: JPEG reproduces them closely
        for (int x = 0; x < w; ++x) {
            unsigned char* p = &px[std::size_t((y * w + x) * 3)];
            p[0] = static_cast<unsigned char>(40 + 5 * x);
            p[1] = static_cast<unsigned char>(30 + 6 * y);
            p[2] = static_cast<unsigned char>(200 - 2 * x - 3 * y);
        }
    for (int quality : {90, 100}) {
        const RgbImage rgb = read_image_rgb_from_memory(stb_jpg(w, h, 3, px, quality));
        const Image y = read_image_from_memory(stb_jpg(w, h, 3, px, quality));
        REQUIRE(y.height() == std::size_t(h));
        REQUIRE(y.width() == std::size_t(w));
        double worst = 0, sum = 0, worst_luma = 0;
        for (std::size_t i = 0; i < y.size(); ++i) {
            for (int k = 0; k < 3; ++k) {
                const double e = std::fabs(rgb[std::size_t(k)][i] - px[i * 3 + std::size_t(k)] / 255.0);
                worst = std::max(worst, e);
                sum += e;
            }
            worst_luma = std::max(worst_luma, std::fabs(y[i] - luma_ref(px[i * 3], px[i * 3 + 1], px[i * 3 + 2]) / 255.0));
        }
        CAPTURE(quality);
        CHECK(worst <= 0.06);
        CHECK(sum / double(3 * y.size()) <= 0.01);
        CHECK(worst_luma <= 0.06);
    }
    // BMP is lossless: 24-bit and 32-bit (alpha ignored), odd width (row padding).
    for (int comp : {3, 4}) {
        for (int bw : {16, 5}) {
            const Bytes p = pattern8(bw, 7, comp);
            const Image img = read_image_from_memory(stb_bmp(bw, 7, comp, p));
            const RgbImage rgb = read_image_rgb_from_memory(stb_bmp(bw, 7, comp, p));
            REQUIRE(img.width() == std::size_t(bw));
            REQUIRE(img.height() == 7);
            for (std::size_t i = 0; i < img.size(); ++i) {
                const unsigned char* q = &p[i * std::size_t(comp)];
                REQUIRE(img[i] == doctest::Approx(luma_ref(q[0], q[1], q[2]) / 255.0).epsilon(1e-6));
                for (int k = 0; k < 3; ++k) REQUIRE(rgb[std::size_t(k)][i] == static_cast<float>(q[k] / 255.0));
            }
        }
    }
}

TEST_CASE("image_io: depth maps map value/maxval*255 (8 and 16 bit); PFM as stored") {
    const Image d8 = read_depth_from_memory(pnm_header("P5", 4, 1, 255) + Bytes{0, 1, 128, 255});
    CHECK(d8(0, 0) == 0.0f);
    CHECK(d8(0, 1) == 1.0f);
    CHECK(d8(0, 2) == 128.0f);
    CHECK(d8(0, 3) == 255.0f);
    const Image d16 = read_depth_from_memory(pnm_header("P5", 3, 1, 65535) + Bytes{0x01, 0x01, 0xff, 0xff, 0x03, 0xe8});
    CHECK(d16(0, 0) == 1.0f);  // 257/65535*255 = 1
    CHECK(d16(0, 1) == 255.0f);
    CHECK(d16(0, 2) == doctest::Approx(1000.0 / 65535 * 255).epsilon(1e-6));
    // PNG 8- and 16-bit, and a grey RGB PNG (luma of equal channels is exact).
    const Bytes p8 = {0, 7, 200, 255};
    const Image dp = read_depth_from_memory(stb_png(4, 1, 1, p8));
    for (std::size_t i = 0; i < 4; ++i) CHECK(dp[i] == static_cast<float>(p8[i]));
    const Image dc = read_depth_from_memory(stb_png(2, 1, 3, Bytes{9, 9, 9, 250, 250, 250}));
    CHECK(dc(0, 0) == 9.0f);
    CHECK(dc(0, 1) == 250.0f);
    // A colour picture: its luma by default; refused on request, naming the first pixel whose
    // channels differ (a grey map stored as RGB is read either way).
    CHECK(read_depth_from_memory(stb_png(2, 1, 3, Bytes{9, 9, 9, 250, 250, 251})).width() == 2);
    CHECK(read_depth_from_memory(stb_png(2, 1, 3, Bytes{9, 9, 9, 250, 250, 250}), "g.png", {}, ColourDepth::refuse)(0, 1) == 250.0f);
    CHECK_THROWS_WITH_AS(read_depth_from_memory(stb_png(2, 1, 3, Bytes{9, 9, 9, 250, 250, 251}), "c.png", {}, ColourDepth::refuse),
                         "prodeb: 'c.png': a depth map has one channel, but this is a colour image (R, G and B differ at row 0, column 1); "
                         "save the depth as a grey image",
                         std::runtime_error);
    const Image dp16 = read_depth_from_memory(png16(2, 1, 1, {65535, 514}));
    CHECK(dp16(0, 0) == 255.0f);
    CHECK(dp16(0, 1) == 2.0f);
    TempDir dir;
    save(dir.file("d.pgm"), pnm_header("P5", 1, 1, 1023) + Bytes{0x03, 0xff});
    CHECK(read_depth(dir.file("d.pgm"))(0, 0) == 255.0f);
    // PFM depth: values taken as stored, any range.
    Bytes f = bytes_of("Pf\n2 1\n-1\n");
    put_f32(f, 300.5f, true);
    put_f32(f, -2.0f, true);
    const Image df = read_depth_from_memory(f);
    CHECK(df(0, 0) == 300.5f);
    CHECK(df(0, 1) == -2.0f);
}

// ---- limits and errors -------------------------------------------------------------------

TEST_CASE("image_io: max_pixels limit for every format, absurd headers fail before allocating") {
    for (const Sample& s : samples()) {
        CAPTURE(s.name);
        ReadOptions tight;
        tight.max_pixels = 16 * 12 - 1;
        const std::string msg = runtime_error_of([&] { read_image_from_memory(s.bytes, s.name, tight); });
        CHECK(contains(msg, "limit"));
        CHECK(contains(msg, s.name));
        tight.max_pixels = 16 * 12;
        CHECK(read_image_from_memory(s.bytes, s.name, tight).size() == 16 * 12);
    }
    CHECK_THROWS_AS(read_image_from_memory(pnm_header("P5", 1, 1, 255) + Bytes{0}, "x", ReadOptions{0}), std::invalid_argument);
    CHECK_THROWS_AS(read_image_from_memory(pnm_header("P5", 1, 1, 255) + Bytes{0}, "x", ReadOptions{1, 0}), std::invalid_argument);

    // The side limit, for every format: 16 wide is refused at max_side 15, read at 16; the
    // message names the limit.
    for (const Sample& s : samples()) {
        CAPTURE(s.name);
        ReadOptions narrow;
        narrow.max_side = 15;
        const std::string msg = runtime_error_of([&] { read_image_from_memory(s.bytes, s.name, narrow); });
        CHECK(contains(msg, "15 pixels per side (max_side)"));
        narrow.max_side = 16;
        CHECK(read_image_from_memory(s.bytes, s.name, narrow).size() == 16 * 12);
    }
    // 100000x100000 claimed: the pixel limit is named first; raised, the side limit; raised too,
    // the file is found truncated (nothing is allocated before the checks).
    const Bytes claim = bytes_of("P5 100000 100000 255\n") + Bytes(10, 0);
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(claim); }), "limit of 268435456 pixels (max_pixels)"));
    ReadOptions raised;
    raised.max_pixels = std::size_t(10000000000ull);
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(claim, "x", raised); }), "limit of 65536 pixels per side (max_side)"));
    raised.max_side = 100000;
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(claim, "x", raised); }), "truncated"));

    // Headers claiming far more than the file holds: errors, not allocations.
    CHECK(contains(runtime_error_of([] { read_image_from_memory(bytes_of("P5 100000 100000 255\n") + Bytes(10, 0)); }), "limit"));
    CHECK(contains(runtime_error_of([] { read_image_from_memory(bytes_of("P6 10000 10000 65535\n") + Bytes(10, 0)); }), "truncated"));
    CHECK(contains(runtime_error_of([] { read_image_from_memory(bytes_of("PF 10000 10000 -1\n") + Bytes(10, 0)); }), "truncated"));
    // PNG: a small IDAT cannot inflate to 10000x10000 (deflate's limit is 1032:1).
    Bytes png = png16(4, 4, 1, std::vector<std::uint16_t>(16, 7));
    for (int k = 0; k < 2; ++k) {  // IHDR width/height at bytes 16..23
        png[16 + 4 * std::size_t(k) + 2] = 0x27;
        png[16 + 4 * std::size_t(k) + 3] = 0x10;
    }
    fix_png_crcs(png);
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(png); }), "compressed data"));
    // JPEG: the frame header claims 8000x8000 in a file of under 1 KB.
    Bytes jpg = stb_jpg(16, 12, 3, pattern8(16, 12, 3), 90);
    std::size_t sof = 2;
    while (!(jpg[sof] == 0xff && jpg[sof + 1] == 0xc0)) ++sof;
    jpg[sof + 5] = 0x1f;  // height 0x1f40 = 8000
    jpg[sof + 6] = 0x40;
    jpg[sof + 7] = 0x1f;  // width
    jpg[sof + 8] = 0x40;
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(jpg); }), "more than"));
    // BMP: width patched to 4000 with 12 rows of 48 bytes.
    Bytes bmp = stb_bmp(16, 12, 3, pattern8(16, 12, 3));
    bmp[18] = 0xa0;
    bmp[19] = 0x0f;
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(bmp); }), "truncated"));
    bmp[18] = 0;
    bmp[19] = 0;
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(bmp); }), "zero size"));
    // Even without a configured limit, sizes whose products would overflow are rejected.
    ReadOptions unlimited;
    unlimited.max_pixels = std::numeric_limits<std::size_t>::max();
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(bytes_of("P5 2147483647 2147483647 255\n") + Bytes(10, 0), "", unlimited); }),
                   "limit"));
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(bytes_of("Pf 2147483647 2147483647 -1\n") + Bytes(10, 0), "", unlimited); }),
                   "limit"));
    Bytes huge = png16(4, 4, 1, std::vector<std::uint16_t>(16, 7));
    for (std::size_t k = 16; k < 24; ++k) huge[k] = (k % 4 == 0) ? 0x7f : 0xff;
    fix_png_crcs(huge);
    CHECK(contains(runtime_error_of([&] { read_image_from_memory(huge, "", unlimited); }), "limit"));
}

TEST_CASE("image_io: every truncation of every format is an error naming the file") {
    for (const Sample& s : samples()) {
        CAPTURE(s.name);
        REQUIRE_NOTHROW(read_image_from_memory(s.bytes, s.name));
        for (std::size_t cut = 0; cut < s.bytes.size(); ++cut) {
            const Bytes part(s.bytes.begin(), s.bytes.begin() + static_cast<std::ptrdiff_t>(cut));
            const std::string msg = runtime_error_of([&] { read_image_from_memory(part, s.name); });
            CAPTURE(cut);
            REQUIRE(contains(msg, "prodeb: '" + s.name + "'"));
        }
    }
    // The same from disk, including an empty file.
    TempDir dir;
    const Sample s = samples()[0];
    for (std::size_t cut : {std::size_t(0), std::size_t(1), std::size_t(8), std::size_t(33), s.bytes.size() / 2, s.bytes.size() - 1}) {
        const std::string path = dir.file(std::string("cut") + std::to_string(cut) + ".png");
        save(path, Bytes(s.bytes.begin(), s.bytes.begin() + static_cast<std::ptrdiff_t>(cut)));
        const std::string msg = runtime_error_of([&] { read_image(path); });
        CAPTURE(cut);
        CHECK(contains(msg, path));
        if (cut == 0) CHECK(contains(msg, "empty"));
    }
}

TEST_CASE("image_io: corrupted bytes of every format give an error or a valid image, never a crash") {
    const unsigned char masks[] = {0xff, 0x01, 0x02, 0x80, 0x10};  // 0x02: SOF0 -> SOF2 (progressive)
    std::size_t decoded = 0, rejected = 0;
    for (const Sample& s : samples()) {
        const bool float_format = s.name.rfind("pfm", 0) == 0;
        const std::size_t n = s.bytes.size();
        const std::size_t step = std::max<std::size_t>(1, n / 250);
        for (std::size_t pos = 0; pos < n; pos += step) {
            for (unsigned char m : masks) {
                Bytes b = s.bytes;
                b[pos] ^= m;
                (check_survives(b, s.name + " flip " + std::to_string(pos), float_format) ? decoded : rejected)++;
                if (s.is_png) {  // with checksums repaired, the corruption reaches stb's decoder
                    fix_png_crcs(b);
                    (check_survives(b, s.name + " flip+crc " + std::to_string(pos), false) ? decoded : rejected)++;
                }
            }
            Bytes z = s.bytes;  // a byte set to zero, and runs of 0xff
            z[pos] = 0;
            check_survives(z, s.name + " zero " + std::to_string(pos), float_format);
            Bytes f = s.bytes;
            for (std::size_t k = pos; k < std::min(n, pos + 4); ++k) f[k] = 0xff;
            check_survives(f, s.name + " ff-run " + std::to_string(pos), float_format);
        }
    }
    // Both outcomes occur (pixel bytes flip values; header bytes are rejected).
    CHECK(decoded > 0);
    CHECK(rejected > 0);
}

TEST_CASE("image_io: missing, empty, directory and unsupported inputs are runtime errors naming the file") {
    TempDir dir;
    const std::string missing = dir.file("nope.png");
    std::string msg = runtime_error_of([&] { read_image(missing); });
    CHECK(contains(msg, "prodeb: '" + missing + "'"));
    CHECK(contains(msg, "cannot open"));
    CHECK(contains(runtime_error_of([&] { read_depth(missing); }), missing));
    CHECK(contains(runtime_error_of([&] { read_image_rgb(missing); }), missing));
    CHECK(contains(runtime_error_of([&] { read_image(dir.path.string()); }), "directory"));
    save(dir.file("empty.pgm"), {});
    CHECK(contains(runtime_error_of([&] { read_image(dir.file("empty.pgm")); }), "empty"));
    save(dir.file("x.gif"), bytes_of("GIF89a\x01\x01\x01\x01xyz"));
    msg = runtime_error_of([&] { read_image(dir.file("x.gif")); });
    CHECK(contains(msg, "unsupported format"));
    CHECK(contains(msg, "x.gif"));
    CHECK(contains(runtime_error_of([] { read_image_from_memory(bytes_of("abc"), "mem-name"); }), "mem-name"));
    // Content decides the format, not the extension.
    save(dir.file("really_pgm.png"), pnm_header("P5", 1, 1, 255) + Bytes{51});
    CHECK(read_image(dir.file("really_pgm.png"))(0, 0) == 0.2f);
}

TEST_CASE("image_io: write errors: unknown extension, empty image, NaN and out-of-range values") {
    TempDir dir;
    const Image img = random_image(4, 5, 7);
    CHECK_THROWS_AS(write_image(dir.file("a.tif"), img), std::invalid_argument);
    CHECK_THROWS_AS(write_image(dir.file("noext"), img), std::invalid_argument);
    CHECK_THROWS_AS(write_image(dir.file("a.ppm"), img), std::invalid_argument);  // grey: .pgm
    CHECK_THROWS_AS(write_image_rgb(dir.file("a.pgm"), RgbImage{img, img, img}), std::invalid_argument);
    CHECK_THROWS_AS(write_image_rgb(dir.file("a.png"), RgbImage{img, img, Image(4, 4)}), std::invalid_argument);
    CHECK_THROWS_AS(write_image(dir.file("a.png"), Image()), std::invalid_argument);

    for (const char* ext : {".png", ".pgm"}) {
        Image bad = img;
        bad(2, 3) = 1.5f;
        const std::string path = dir.file(std::string("r") + ext);
        try {
            write_image(path, bad);
            FAIL("no exception");
        } catch (const std::domain_error& e) {
            CHECK(contains(e.what(), path));
            CHECK(contains(e.what(), "row 2, column 3"));
        }
        bad(2, 3) = -0.01f;
        CHECK_THROWS_AS(write_image(path, bad), std::domain_error);
        // Explicit clamping.
        bad(2, 3) = -0.01f;
        bad(0, 0) = 7.0f;
        bad(0, 1) = std::numeric_limits<float>::infinity();
        WriteOptions clamp;
        clamp.clamp = true;
        write_image(path, bad, clamp);
        const Image back = read_image(path);
        CHECK(back(2, 3) == 0.0f);
        CHECK(back(0, 0) == 1.0f);
        CHECK(back(0, 1) == 1.0f);
        // NaN is never clamped.
        bad(1, 1) = std::numeric_limits<float>::quiet_NaN();
        CHECK_THROWS_AS(write_image(path, bad, clamp), std::domain_error);
    }
    Image inf = img;
    inf(0, 0) = -std::numeric_limits<float>::infinity();
    CHECK_THROWS_AS(write_image(dir.file("i.pfm"), inf), std::domain_error);
}

TEST_CASE("image_io: writes are atomic: no temporary files, no partial output") {
    TempDir dir;
    const Image a = random_image(6, 7, 11), b = random_image(6, 7, 12);
    const std::string out = dir.file("out.pgm");
    write_image(out, a);
    CHECK(dir.listing() == std::set<std::string>{"out.pgm"});
    write_image(out, b);  // replaces
    CHECK(max_abs_diff(read_image(out), b) <= 0.5f / 65535 + 1e-7f);
    CHECK(dir.listing() == std::set<std::string>{"out.pgm"});

    // A failed encode (NaN) leaves the old file untouched.
    const Bytes before = load(out);
    Image nan = a;
    nan(5, 6) = std::numeric_limits<float>::quiet_NaN();
    for (const char* name : {"out.pgm", "out.png", "out.pfm"}) CHECK_THROWS_AS(write_image(dir.file(name), nan), std::domain_error);
    CHECK(load(out) == before);
    CHECK(dir.listing() == std::set<std::string>{"out.pgm"});

    // Into a directory that does not exist: an error naming the file, nothing created.
    const std::string nowhere = dir.file("no_such_dir/x.png");
    const std::string msg = runtime_error_of([&] { write_image(nowhere, a); });
    CHECK(contains(msg, nowhere));
    CHECK(dir.listing() == std::set<std::string>{"out.pgm"});

    // Over an existing directory: the rename fails and the temporary file is removed.
    fs::create_directory(dir.path / "d.png");
    CHECK(contains(runtime_error_of([&] { write_image(dir.file("d.png"), a); }), "d.png"));
    CHECK(dir.listing() == std::set<std::string>{"d.png", "out.pgm"});

    // Concurrent writers of one file: every write completes and the result is one of them.
    const Image imgs[4] = {random_image(6, 7, 20), random_image(6, 7, 21), random_image(6, 7, 22), random_image(6, 7, 23)};
    std::atomic<int> failures{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t)
        threads.emplace_back([&, t] {
            try {
                for (int k = 0; k < 5; ++k) write_image(dir.file("same.pfm"), imgs[t]);
            } catch (...) {
                ++failures;
            }
        });
    for (auto& th : threads) th.join();
    CHECK(failures.load() == 0);
    const Image last = read_image(dir.file("same.pfm"));
    int matches = 0;
    for (const Image& im : imgs) matches += max_abs_diff(last, im) == 0.0f;
    CHECK(matches == 1);
    CHECK(dir.listing() == std::set<std::string>{"d.png", "out.pgm", "same.pfm"});
}
// ---- fuzz findings (tests/fuzz/, docs/robustness.md), one test each --------------------------

TEST_CASE("fuzz finding: a JPEG scan using a Huffman table no segment defined is an error; stb's assertions throw, nothing leaked") {
    // Found by fuzz_image_decode: Debian's stb_image 2.27 decodes such a scan with whatever its
    // uninitialised table memory holds, and asserts in stbi__jpeg_huff_decode (an abort; under
    // NDEBUG, tables indexed out of range). check_jpeg refuses the file before stb sees it.
    const std::string path = std::string(PRODEB_TEST_DATA_DIR) + "/fuzz_findings/jpeg_huffman_assertion.jpg";
    for (int k = 0; k < 2; ++k) {  // the fuzzer crashed on the second decode of the same bytes
        const std::string msg = runtime_error_of([&] { (void)read_image(path); });
        CHECK(contains(msg, "jpeg_huffman_assertion.jpg"));
        CHECK(contains(msg, "corrupt JPEG: scan 1 uses Huffman table AC 0, which no DHT segment before it defines"));
        CHECK(contains(runtime_error_of([&] { (void)read_depth(path); }), "Huffman table AC 0"));
    }
    // A valid JPEG decodes as before after the failure, baseline and (through stb's own encoder
    // being baseline only) the same file's tables.
    CHECK(read_image_from_memory(stb_jpg(16, 12, 3, pattern8(16, 12, 3), 90)).size() == 16 * 12);
#if defined(PRODEB_STB_IMAGE_OWN_COPY)
    // Any other failed stb assertion throws, and what the abandoned decode allocated is freed
    // (ASan's leak check runs over this test).
    CHECK_THROWS_AS(STBI_ASSERT(1 + 1 == 3), io_detail::StbAssertionFailure);
    CHECK_THROWS_WITH_AS(
        [] {
            io_detail::StbDecodeScope scope;
            void* kept = STBI_MALLOC(100);
            void* grown = STBI_REALLOC(STBI_MALLOC(10), 1000);
            STBI_FREE(kept);
            static_cast<unsigned char*>(grown)[999] = 1;
            STBI_ASSERT(grown == nullptr);
        }(),
        doctest::Contains("consistency check failed (grown == nullptr)"), io_detail::StbAssertionFailure);
    CHECK(io_detail::stb_live_allocations() == nullptr);
#endif
}

}  // namespace test_image_io
