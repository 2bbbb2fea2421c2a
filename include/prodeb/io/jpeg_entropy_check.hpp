// SPDX-License-Identifier: MIT
// prodeb — a walk through a JPEG's entropy-coded data the way stb_image decodes it (internal).
//
// Debian's stb_image 2.27 decodes a scan whose entropy-coded data run out before its last block
// by reading zero bits after them; on the way its bit counter goes negative and its bit reader
// shifts by 32 or more bits, which is undefined behaviour (tests/fuzz/ found it: docs/robustness.md,
// finding 2). Its DC predictor sums and their products with the quantiser can also leave int.
// stb 2.28 refuses such files; this walk gives 2.27, and whatever stb a program brings, the same
// protection. It follows stb's decoding of every scan stb would decode — its marker loop, bit
// reader, block order, restart handling and, for progressive files, which coefficients are
// non-zero (a refinement scan reads one bit for each of them) — without dequantising or
// transforming anything, and refuses the file when a segment's data are used up before its blocks
// are, or a DC value leaves int. An encoder never writes a segment shorter than its blocks, so no
// valid file is refused. Cost: stb's Huffman decoding once more, and for progressive files 8 bytes
// per 8x8 block (stb itself keeps 128). Run it after the size limits: it allocates that much.
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/io/io_error.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

PRODEB_BEGIN_NAMESPACE
namespace io_detail {

class JpegEntropyCheck {
public:
    JpegEntropyCheck(std::span<const unsigned char> bytes, const std::string& name) : b_(bytes), name_(name) {}

    /// Mirrors stbi__decode_jpeg_image: throws (fail) where stb would fail or would run out of data.
    void run() {
        if (get_marker() != 0xd8) corrupt("no start-of-image marker");
        int m = get_marker();
        while (!is_sof(m)) {
            process_marker(m);
            m = get_marker();
            while (m == no_marker) {
                if (pos_ >= b_.size()) corrupt("no frame header (SOF)");
                m = get_marker();
            }
        }
        progressive_ = m == 0xc2;
        frame_header();
        m = get_marker();
        while (m != 0xd9) {
            if (m == 0xda) {
                scan_header();
                scan();
                if (marker_ == no_marker) {  // stb skips to the next 0xff and takes the byte after it as the marker
                    while (pos_ < b_.size()) {
                        if (get8() == 0xff) {
                            marker_ = get8();
                            break;
                        }
                    }
                }
            } else if (m == 0xdc) {  // DNL
                const int ld = get16(), nl = get16();
                if (ld != 4 || nl != height_) corrupt("bad DNL segment");
            } else {
                process_marker(m);
            }
            m = get_marker();
        }
    }

private:
    static constexpr int no_marker = 0xff;
    static constexpr std::array<std::uint8_t, 64 + 15> dezigzag = {
        0,  1,  8,  16, 9,  2,  3,  10, 17, 24, 32, 25, 18, 11, 4,  5,  12, 19, 26, 33, 40, 48, 41, 34, 27, 20, 13,
        6,  7,  14, 21, 28, 35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23, 30, 37, 44, 51, 58, 59, 52, 45, 38, 31,
        39, 46, 53, 60, 61, 54, 47, 55, 62, 63, 63, 63, 63, 63, 63, 63, 63, 63, 63, 63, 63, 63, 63, 63, 63};

    static constexpr int fast_bits = 9;
    struct Huffman {  // canonical codes as stb builds them: maxcode preshifted to 16 bits, delta = index - code
        std::array<std::uint8_t, 256> values{};
        std::array<std::uint8_t, 257> size{};                 // code length of each symbol index
        std::array<std::uint8_t, 1 << fast_bits> fast{};      // symbol index of a code of <= fast_bits bits; 255: longer
        std::array<std::uint32_t, 18> maxcode{};
        std::array<int, 17> delta{};
        int count = 0;
        bool defined = false;
    };
    struct Component {
        int id = 0, h = 1, v = 1, tq = 0, hd = 0, ha = 0;
        int x = 0, y = 0;                      // samples in the component
        std::size_t coeff_w = 0;               // blocks per row of the padded grid (progressive)
        std::vector<std::uint64_t> nonzero;    // progressive: bit z set = coefficient z (natural order) is non-zero
        std::int64_t dc_pred = 0;
    };

    std::span<const unsigned char> b_;
    const std::string& name_;
    std::size_t pos_ = 0;
    // Bit reader, as stb's: `bits_` buffered bits at the top of `buffer_`; after a marker only zeros.
    std::uint32_t buffer_ = 0;
    int bits_ = 0;
    bool nomore_ = false;
    int marker_ = no_marker;
    std::uint64_t data_bits_ = 0, used_bits_ = 0;  // this segment's data read / bits decoded
    // Frame and tables.
    bool progressive_ = false;
    int width_ = 0, height_ = 0, mcus_x_ = 0, mcus_y_ = 0;
    std::vector<Component> comps_;
    std::array<std::array<Huffman, 4>, 2> huffman_{};  // [DC 0 / AC 1][slot]
    std::array<int, 4> dc_quant_{-1, -1, -1, -1};     // first entry of each quantisation table; -1: undefined
    int restart_interval_ = 0;
    // Scan.
    int scans_ = 0, scan_n_ = 0, ss_ = 0, se_ = 0, ah_ = 0, al_ = 0;
    std::array<int, 4> order_{};
    int todo_ = 0, eob_run_ = 0;

    [[noreturn]] void corrupt(const std::string& what) const { fail(name_, "corrupt JPEG: " + what); }
    [[noreturn]] void scan_corrupt(const std::string& what) const { corrupt("scan " + std::to_string(scans_) + ": " + what); }
    [[noreturn]] void ran_out() const { scan_corrupt("its entropy-coded data end before its blocks do"); }
    static bool is_sof(int m) noexcept { return m == 0xc0 || m == 0xc1 || m == 0xc2; }
    static bool is_restart(int m) noexcept { return m >= 0xd0 && m <= 0xd7; }
    static std::uint32_t bmask(int n) noexcept { return (std::uint32_t(1) << n) - 1; }  // n <= 16
    static std::uint32_t rotl(std::uint32_t x, int n) noexcept { return (x << n) | (x >> ((32 - n) & 31)); }

    int get8() noexcept { return pos_ < b_.size() ? b_[pos_++] : 0; }  // stb reads zeros at the end
    int get16() noexcept {
        const int hi = get8();
        return (hi << 8) | get8();
    }
    int get_marker() noexcept {
        if (marker_ != no_marker) {
            const int m = marker_;
            marker_ = no_marker;
            return m;
        }
        int x = get8();
        if (x != 0xff) return no_marker;
        while (x == 0xff) x = get8();
        return x;
    }

    void process_marker(int m) {
        switch (m) {
            case no_marker: corrupt("expected a marker at byte " + std::to_string(pos_));
            case 0xdd:  // DRI
                if (get16() != 4) corrupt("bad DRI segment length");
                restart_interval_ = get16();
                return;
            case 0xdb: {  // DQT
                int left = get16() - 2;
                while (left > 0) {
                    const int q = get8(), precision = q >> 4, t = q & 15;
                    if (precision > 1 || t > 3) corrupt("bad quantisation table header");
                    for (int i = 0; i < 64; ++i) {
                        const int value = precision ? get16() : get8();
                        if (i == 0) dc_quant_[std::size_t(t)] = value;
                    }
                    left -= precision ? 129 : 65;
                }
                if (left != 0) corrupt("bad DQT segment length");
                return;
            }
            case 0xc4: {  // DHT
                int left = get16() - 2;
                while (left > 0) {
                    const int q = get8(), tc = q >> 4, th = q & 15;
                    if (tc > 1 || th > 3) corrupt("bad Huffman table header");
                    std::array<int, 16> sizes{};
                    int n = 0;
                    for (int& s : sizes) n += s = get8();
                    if (n > 256) corrupt("Huffman table of " + std::to_string(n) + " codes");
                    Huffman& h = huffman_[std::size_t(tc)][std::size_t(th)];
                    build(h, sizes);
                    for (int i = 0; i < n; ++i) h.values[std::size_t(i)] = static_cast<std::uint8_t>(get8());
                    left -= 17 + n;
                }
                if (left != 0) corrupt("bad DHT segment length");
                return;
            }
            default: break;
        }
        if ((m >= 0xe0 && m <= 0xef) || m == 0xfe) {  // APPn, COM
            const int len = get16();
            if (len < 2) corrupt("bad APP/COM segment length");
            pos_ = std::min(b_.size(), pos_ + std::size_t(len - 2));
            return;
        }
        corrupt("unknown marker 0x" + hex(m));
    }
    static std::string hex(int m) {
        const char* digits = "0123456789abcdef";
        return {digits[(m >> 4) & 15], digits[m & 15]};
    }

    void build(Huffman& h, const std::array<int, 16>& sizes) {
        h.size.fill(0);
        h.fast.fill(255);
        int k = 0;
        for (int i = 0; i < 16; ++i)
            for (int j = 0; j < sizes[std::size_t(i)]; ++j) h.size[std::size_t(k++)] = static_cast<std::uint8_t>(i + 1);
        h.count = k;
        std::uint32_t code = 0;
        k = 0;
        for (int j = 1; j <= 16; ++j) {
            h.delta[std::size_t(j)] = k - int(code);
            if (h.size[std::size_t(k)] == j) {
                while (h.size[std::size_t(k)] == j) {
                    if (j <= fast_bits) {  // every fast_bits-bit prefix that starts with this code
                        const std::uint32_t first = code << (fast_bits - j), n = std::uint32_t(1) << (fast_bits - j);
                        for (std::uint32_t c = first; c < first + n && c < h.fast.size(); ++c) h.fast[c] = static_cast<std::uint8_t>(k);
                    }
                    ++k, ++code;
                }
                if (code - 1 >= (std::uint32_t(1) << j)) corrupt("bad Huffman code lengths");
            }
            h.maxcode[std::size_t(j)] = code << (16 - j);
            code <<= 1;
        }
        h.maxcode[17] = 0xffffffffu;
        h.defined = true;
    }

    void frame_header() {
        const int lf = get16();
        if (lf < 11) corrupt("bad frame header length");
        if (get8() != 8) corrupt("only 8-bit samples are supported");
        height_ = get16();
        width_ = get16();
        if (height_ == 0 || width_ == 0) corrupt("frame of zero size");
        const int c = get8();
        if (c != 1 && c != 3 && c != 4) corrupt("frame of " + std::to_string(c) + " components");
        if (lf != 8 + 3 * c) corrupt("bad frame header length");
        comps_.assign(std::size_t(c), Component{});
        int hmax = 1, vmax = 1;
        for (Component& k : comps_) {
            k.id = get8();
            const int q = get8();
            k.h = q >> 4;
            k.v = q & 15;
            k.tq = get8();
            if (k.h < 1 || k.h > 4 || k.v < 1 || k.v > 4 || k.tq > 3) corrupt("bad component sampling or table");
            hmax = std::max(hmax, k.h);
            vmax = std::max(vmax, k.v);
        }
        for (const Component& k : comps_)
            if (hmax % k.h != 0 || vmax % k.v != 0) corrupt("non-integer sampling ratio");
        mcus_x_ = (width_ + 8 * hmax - 1) / (8 * hmax);
        mcus_y_ = (height_ + 8 * vmax - 1) / (8 * vmax);
        for (Component& k : comps_) {
            k.x = (width_ * k.h + hmax - 1) / hmax;
            k.y = (height_ * k.v + vmax - 1) / vmax;
            k.coeff_w = std::size_t(mcus_x_) * std::size_t(k.h);
            if (progressive_) k.nonzero.assign(k.coeff_w * std::size_t(mcus_y_) * std::size_t(k.v), 0);
        }
    }

    void scan_header() {
        ++scans_;
        const int ls = get16();
        scan_n_ = get8();
        if (scan_n_ < 1 || scan_n_ > 4 || scan_n_ > int(comps_.size())) scan_corrupt("bad component count");
        if (ls != 6 + 2 * scan_n_) scan_corrupt("bad header length");
        for (int i = 0; i < scan_n_; ++i) {
            const int id = get8(), q = get8();
            std::size_t which = 0;
            while (which < comps_.size() && comps_[which].id != id) ++which;
            if (which == comps_.size()) scan_corrupt("names no component of the frame");
            comps_[which].hd = q >> 4;
            comps_[which].ha = q & 15;
            if (comps_[which].hd > 3 || comps_[which].ha > 3) scan_corrupt("bad Huffman table slot");
            order_[std::size_t(i)] = int(which);
        }
        ss_ = get8();
        se_ = get8();
        const int a = get8();
        ah_ = a >> 4;
        al_ = a & 15;
        if (progressive_) {
            if (ss_ > 63 || se_ > 63 || ss_ > se_ || ah_ > 13 || al_ > 13) scan_corrupt("bad progressive parameters");
        } else {
            if (ss_ != 0 || ah_ != 0 || al_ != 0) scan_corrupt("bad parameters");
            se_ = 63;
        }
        for (int i = 0; i < scan_n_; ++i) {
            const Component& k = comps_[std::size_t(order_[std::size_t(i)])];
            if (!progressive_ && dc_quant_[std::size_t(k.tq)] < 0)
                scan_corrupt("uses quantisation table " + std::to_string(k.tq) + ", which no DQT segment defines");
        }
    }

    void reset() noexcept {
        buffer_ = 0;
        bits_ = 0;
        nomore_ = false;
        marker_ = no_marker;
        data_bits_ = used_bits_ = 0;
        for (Component& k : comps_) k.dc_pred = 0;
        todo_ = restart_interval_ ? restart_interval_ : 0x7fffffff;
        eob_run_ = 0;
    }

    /// stbi__parse_entropy_coded_data: the same blocks in the same order.
    void scan() {
        reset();
        if (scan_n_ == 1) {  // non-interleaved: every block of the component is an MCU
            const std::size_t n = std::size_t(order_[0]);
            const int w = (comps_[n].x + 7) >> 3, h = (comps_[n].y + 7) >> 3;
            for (int j = 0; j < h; ++j)
                for (int i = 0; i < w; ++i) {
                    block(n, std::size_t(i) + std::size_t(j) * comps_[n].coeff_w, false);
                    if (restart_ends_scan(std::int64_t(j) * w + i + 1, std::int64_t(w) * h)) return;
                }
            return;
        }
        for (int j = 0; j < mcus_y_; ++j)
            for (int i = 0; i < mcus_x_; ++i) {
                for (int s = 0; s < scan_n_; ++s) {
                    const std::size_t n = std::size_t(order_[std::size_t(s)]);
                    const Component& k = comps_[n];
                    for (int y = 0; y < k.v; ++y)
                        for (int x = 0; x < k.h; ++x)
                            block(n, std::size_t(i * k.h + x) + std::size_t(j * k.v + y) * k.coeff_w, true);
                }
                if (restart_ends_scan(std::int64_t(j) * mcus_x_ + i + 1, std::int64_t(mcus_x_) * mcus_y_)) return;
            }
    }
    /// After MCU `done` of `total`: at the end of a restart interval stb wants a restart marker
    /// next and ends the scan without one, leaving the rest of the image undecoded. An encoder
    /// writes one after every interval but the last, so a missing one is refused.
    bool restart_ends_scan(std::int64_t done, std::int64_t total) {
        if (--todo_ > 0) return false;
        if (bits_ < 24) grow();
        if (!is_restart(marker_)) {
            if (done < total)
                scan_corrupt("no restart marker after MCU " + std::to_string(done) + " of " + std::to_string(total) +
                             " (data missing or left over)");
            return true;
        }
        reset();
        return false;
    }

    void block(std::size_t n, std::size_t index, bool interleaved) {
        if (!progressive_) return baseline_block(comps_[n]);
        if (interleaved || ss_ == 0) return dc_block(comps_[n], index);
        ac_block(comps_[n], index);
    }

    void grow() {
        do {
            int byte = nomore_ ? 0 : get8();
            if (byte == 0xff) {
                int c = get8();
                while (c == 0xff) c = get8();
                if (c != 0) {
                    marker_ = c;
                    nomore_ = true;
                    return;
                }
            }
            if (!nomore_) data_bits_ += 8;
            if (bits_ < 0) ran_out();  // not reached: use() refuses first
            buffer_ |= std::uint32_t(byte) << (24 - bits_);
            bits_ += 8;
        } while (bits_ <= 24);
    }
    void use(int n) {
        bits_ -= n;
        used_bits_ += std::uint64_t(n);
        if (used_bits_ > data_bits_) ran_out();
    }
    const Huffman& table(int cls, int slot) const {
        const Huffman& h = huffman_[std::size_t(cls)][std::size_t(slot)];
        if (!h.defined)
            scan_corrupt(std::string("uses Huffman table ") + (cls ? "AC " : "DC ") + std::to_string(slot) + ", which no DHT segment defines");
        return h;
    }
    int decode(const Huffman& h) {
        if (bits_ < 16) grow();
        const int f = h.fast[buffer_ >> (32 - fast_bits)];
        if (f != 255) {
            const int s = h.size[std::size_t(f)];
            if (s > bits_) ran_out();
            buffer_ <<= s;
            use(s);
            return h.values[std::size_t(f)];
        }
        const std::uint32_t top = buffer_ >> 16;
        int k = fast_bits + 1;  // no shorter code starts these bits
        while (k <= 16 && top >= h.maxcode[std::size_t(k)]) ++k;
        if (k == 17) scan_corrupt("holds a code its Huffman table does not define");
        if (k > bits_) ran_out();
        const int c = int((buffer_ >> (32 - k)) & bmask(k)) + h.delta[std::size_t(k)];
        if (c < 0 || c >= h.count) corrupt("bad Huffman code");  // not reached for canonical codes
        buffer_ <<= k;
        use(k);
        return h.values[std::size_t(c)];
    }
    int receive_extend(int n) {  // n in 1..15
        if (bits_ < n) grow();
        const int sign = int(buffer_ >> 31);
        std::uint32_t k = rotl(buffer_, n);
        buffer_ = k & ~bmask(n);
        k &= bmask(n);
        use(n);
        return int(k) + ((1 - (1 << n)) & (sign - 1));
    }
    int bits(int n) {  // n in 1..14
        if (bits_ < n) grow();
        std::uint32_t k = rotl(buffer_, n);
        buffer_ = k & ~bmask(n);
        k &= bmask(n);
        use(n);
        return int(k);
    }
    bool bit() {
        if (bits_ < 1) grow();
        const std::uint32_t k = buffer_;
        buffer_ <<= 1;
        use(1);
        return (k & 0x80000000u) != 0;
    }
    void add_dc(Component& k, int diff, std::int64_t factor) {
        constexpr std::int64_t lo = std::numeric_limits<int>::min(), hi = std::numeric_limits<int>::max();
        const std::int64_t dc = k.dc_pred + diff;
        if (dc < lo || dc > hi || dc * factor < lo || dc * factor > hi)
            scan_corrupt("its DC values leave the integer range");
        k.dc_pred = dc;
    }

    void baseline_block(Component& k) {
        const Huffman& dc = table(0, k.hd);
        const Huffman& ac = table(1, k.ha);
        if (bits_ < 16) grow();
        const int t = decode(dc);
        if (t > 15) scan_corrupt("bad DC code");
        add_dc(k, t ? receive_extend(t) : 0, dc_quant_[std::size_t(k.tq)]);
        int z = 1;
        do {
            if (bits_ < 16) grow();
            const int rs = decode(ac), s = rs & 15, r = rs >> 4;
            if (s == 0) {
                if (rs != 0xf0) break;
                z += 16;
            } else {
                z += r;
                receive_extend(s);
                ++z;
            }
        } while (z < 64);
    }

    void dc_block(Component& k, std::size_t index) {
        if (se_ != 0) scan_corrupt("mixes DC and AC coefficients");
        if (bits_ < 16) grow();
        if (ah_ == 0) {
            k.nonzero[index] = 0;  // stb clears the whole block here
            const int t = decode(table(0, k.hd));
            if (t > 15) scan_corrupt("bad DC code");
            add_dc(k, t ? receive_extend(t) : 0, std::int64_t(1) << al_);
        } else {
            bit();
        }
    }

    void ac_block(Component& k, std::size_t index) {
        const Huffman& ac = table(1, k.ha);
        std::uint64_t& nonzero = k.nonzero[index];
        auto is_set = [&](int z) { return (nonzero >> dezigzag[std::size_t(z)] & 1u) != 0; };
        auto assign = [&](int z, bool set) {
            const std::uint64_t b = std::uint64_t(1) << dezigzag[std::size_t(z)];
            nonzero = set ? nonzero | b : nonzero & ~b;
        };
        if (ah_ == 0) {  // first scan of these coefficients
            if (eob_run_) {
                --eob_run_;
                return;
            }
            int z = ss_;
            do {
                if (bits_ < 16) grow();
                const int rs = decode(ac), s = rs & 15, r = rs >> 4;
                if (s == 0) {
                    if (r < 15) {
                        eob_run_ = 1 << r;
                        if (r) eob_run_ += bits(r);
                        --eob_run_;
                        break;
                    }
                    z += 16;
                } else {
                    z += r;
                    const int value = receive_extend(s);
                    assign(z++, ((std::uint32_t(value) << al_) & 0xffffu) != 0);  // stb stores it as a short
                }
            } while (z <= se_);
            return;
        }
        // Refinement: one correction bit for every coefficient already non-zero.
        if (eob_run_) {
            --eob_run_;
            for (int z = ss_; z <= se_; ++z)
                if (is_set(z)) bit();
            return;
        }
        int z = ss_;
        do {
            const int rs = decode(ac);
            int s = rs & 15, r = rs >> 4;
            if (s == 0) {
                if (r < 15) {
                    eob_run_ = (1 << r) - 1;
                    if (r) eob_run_ += bits(r);
                    r = 64;
                }
            } else {
                if (s != 1) scan_corrupt("bad refinement code");
                bit();  // the new coefficient's sign
            }
            while (z <= se_) {
                const int at = z++;
                if (is_set(at)) {
                    bit();
                } else {
                    if (r == 0) {
                        if (s != 0) assign(at, true);
                        break;
                    }
                    --r;
                }
            }
        } while (z <= se_);
    }
};

/// Refuses a JPEG (fail, naming `name`) whose entropy-coded data stb_image would decode past their
/// end, or whose DC values leave int; see the file comment.
inline void check_jpeg_entropy(std::span<const unsigned char> b, const std::string& name) { JpegEntropyCheck(b, name).run(); }

}  // namespace io_detail
PRODEB_END_NAMESPACE
