// SPDX-License-Identifier: MIT
// prodeb — a 5×7 bitmap font for labels drawn into images (the demo's montage: method, PSNR, SSIM,
// ms under each panel), so that a picture carries its own captions without any font library.
//
// Upper-case letters, digits and the punctuation labels use; lower case is drawn as upper case and
// any other character as a filled box, so a label never silently loses a character. Each glyph is
// 7 rows of 5 pixels ('#' lit), one character cell is 6×8 pixels (one column and one row of space).
#pragma once

#include "prodeb/config.hpp"
#include "prodeb/image.hpp"

#include <array>
#include <cstddef>
#include <string_view>

PRODEB_BEGIN_NAMESPACE
namespace report {

inline constexpr std::size_t glyph_width = 5, glyph_height = 7, cell_width = 6, cell_height = 8;

namespace font_detail {
struct Glyph {
    char c;
    const char* rows;  // 7 rows of 5, separated by '|'
};
// clang-format off
inline constexpr std::array<Glyph, 56> glyphs{{
    {' ', ".....|.....|.....|.....|.....|.....|....."},
    {'0', ".###.|#...#|#..##|#.#.#|##..#|#...#|.###."},
    {'1', "..#..|.##..|..#..|..#..|..#..|..#..|.###."},
    {'2', ".###.|#...#|....#|...#.|..#..|.#...|#####"},
    {'3', "#####|...#.|..#..|...#.|....#|#...#|.###."},
    {'4', "...#.|..##.|.#.#.|#..#.|#####|...#.|...#."},
    {'5', "#####|#....|####.|....#|....#|#...#|.###."},
    {'6', "..##.|.#...|#....|####.|#...#|#...#|.###."},
    {'7', "#####|....#|...#.|..#..|.#...|.#...|.#..."},
    {'8', ".###.|#...#|#...#|.###.|#...#|#...#|.###."},
    {'9', ".###.|#...#|#...#|.####|....#|...#.|.##.."},
    {'A', ".###.|#...#|#...#|#####|#...#|#...#|#...#"},
    {'B', "####.|#...#|#...#|####.|#...#|#...#|####."},
    {'C', ".###.|#...#|#....|#....|#....|#...#|.###."},
    {'D', "###..|#..#.|#...#|#...#|#...#|#..#.|###.."},
    {'E', "#####|#....|#....|####.|#....|#....|#####"},
    {'F', "#####|#....|#....|####.|#....|#....|#...."},
    {'G', ".###.|#...#|#....|#.###|#...#|#...#|.####"},
    {'H', "#...#|#...#|#...#|#####|#...#|#...#|#...#"},
    {'I', ".###.|..#..|..#..|..#..|..#..|..#..|.###."},
    {'J', "..###|...#.|...#.|...#.|...#.|#..#.|.##.."},
    {'K', "#...#|#..#.|#.#..|##...|#.#..|#..#.|#...#"},
    {'L', "#....|#....|#....|#....|#....|#....|#####"},
    {'M', "#...#|##.##|#.#.#|#.#.#|#...#|#...#|#...#"},
    {'N', "#...#|#...#|##..#|#.#.#|#..##|#...#|#...#"},
    {'O', ".###.|#...#|#...#|#...#|#...#|#...#|.###."},
    {'P', "####.|#...#|#...#|####.|#....|#....|#...."},
    {'Q', ".###.|#...#|#...#|#...#|#.#.#|#..#.|.##.#"},
    {'R', "####.|#...#|#...#|####.|#.#..|#..#.|#...#"},
    {'S', ".####|#....|#....|.###.|....#|....#|####."},
    {'T', "#####|..#..|..#..|..#..|..#..|..#..|..#.."},
    {'U', "#...#|#...#|#...#|#...#|#...#|#...#|.###."},
    {'V', "#...#|#...#|#...#|#...#|#...#|.#.#.|..#.."},
    {'W', "#...#|#...#|#...#|#.#.#|#.#.#|#.#.#|.#.#."},
    {'X', "#...#|#...#|.#.#.|..#..|.#.#.|#...#|#...#"},
    {'Y', "#...#|#...#|.#.#.|..#..|..#..|..#..|..#.."},
    {'Z', "#####|....#|...#.|..#..|.#...|#....|#####"},
    {'.', ".....|.....|.....|.....|.....|.##..|.##.."},
    {',', ".....|.....|.....|.....|.##..|..#..|.#..."},
    {':', ".....|.##..|.##..|.....|.##..|.##..|....."},
    {'-', ".....|.....|.....|#####|.....|.....|....."},
    {'+', ".....|..#..|..#..|#####|..#..|..#..|....."},
    {'=', ".....|.....|#####|.....|#####|.....|....."},
    {'(', "...#.|..#..|.#...|.#...|.#...|..#..|...#."},
    {')', ".#...|..#..|...#.|...#.|...#.|..#..|.#..."},
    {'[', ".###.|.#...|.#...|.#...|.#...|.#...|.###."},
    {']', ".###.|...#.|...#.|...#.|...#.|...#.|.###."},
    {'/', ".....|....#|...#.|..#..|.#...|#....|....."},
    {'%', "##...|##..#|...#.|..#..|.#...|#..##|...##"},
    {'\'', "..#..|..#..|.#...|.....|.....|.....|....."},
    {'_', ".....|.....|.....|.....|.....|.....|#####"},
    {'#', ".#.#.|.#.#.|#####|.#.#.|#####|.#.#.|.#.#."},
    {'*', ".....|..#..|#.#.#|.###.|#.#.#|..#..|....."},
    {'<', "...#.|..#..|.#...|#....|.#...|..#..|...#."},
    {'>', ".#...|..#..|...#.|....#|...#.|..#..|.#..."},
    {'x', ".....|.....|#...#|.#.#.|..#..|.#.#.|#...#"},  // 'x' itself: "3x3", "2.0x"
}};
// clang-format on
inline constexpr const char* box = "#####|#####|#####|#####|#####|#####|#####";

constexpr char upper(char c) noexcept { return c >= 'a' && c <= 'z' && c != 'x' ? static_cast<char>(c - 'a' + 'A') : c; }

constexpr const char* rows_of(char c) noexcept {
    c = upper(c);
    for (const Glyph& g : glyphs)
        if (g.c == c) return g.rows;
    return box;
}
}  // namespace font_detail

/// Whether the font has a glyph of its own for c (lower case counts, as upper case).
constexpr bool font_has(char c) noexcept { return font_detail::rows_of(c) != font_detail::box || c == '#'; }

/// Width in pixels of `text` at `scale` (cell_width·scale per character).
constexpr std::size_t text_width(std::string_view text, std::size_t scale = 1) noexcept { return text.size() * cell_width * scale; }

/// Draws `text` with its top-left cell corner at (y, x), lit pixels set to `value`, each font pixel a
/// scale×scale square; whatever falls outside the image is cut off.
inline void draw_text(Image& img, std::size_t y, std::size_t x, std::string_view text, float value, std::size_t scale = 1) {
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char* rows = font_detail::rows_of(text[i]);
        for (std::size_t r = 0; r < glyph_height; ++r)
            for (std::size_t c = 0; c < glyph_width; ++c) {
                if (rows[r * (glyph_width + 1) + c] != '#') continue;
                for (std::size_t dy = 0; dy < scale; ++dy)
                    for (std::size_t dx = 0; dx < scale; ++dx) {
                        const std::size_t py = y + r * scale + dy, px = x + (i * cell_width + c) * scale + dx;
                        if (py < img.height() && px < img.width()) img(py, px) = value;
                    }
            }
    }
}

}  // namespace report
PRODEB_END_NAMESPACE
