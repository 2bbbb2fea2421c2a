// SPDX-License-Identifier: MIT
// prodeb::parse_decimal: what the option and list parsers take as a number.
#include <doctest/doctest.h>
#include "prodeb/decimal.hpp"

#include <optional>
#include <string>

namespace test_decimal {  // one namespace per file: the suite is built as a unity build

using prodeb::parse_decimal;

TEST_CASE("parse_decimal: decimal numbers with sign, point and exponent") {
    CHECK(parse_decimal("16") == 16.0);
    CHECK(parse_decimal("-1.5") == -1.5);
    CHECK(parse_decimal("+2") == 2.0);
    CHECK(parse_decimal(".5") == 0.5);
    CHECK(parse_decimal("-.25") == -0.25);
    CHECK(parse_decimal("3e-4") == 3e-4);
    CHECK(parse_decimal("1.6E2") == 160.0);
}

TEST_CASE("parse_decimal: hexadecimal, inf, nan, spaces and junk are refused") {
    for (const char* text : {"0x10", "0X1p3", "inf", "-inf", "nan", "infinity", " 16", "16 ", "16a", "", "+", "-", "+-1", "--1", "1e400", "e5", "1,5"}) {
        INFO(std::string(text));
        CHECK(parse_decimal(text) == std::nullopt);
    }
}

}  // namespace test_decimal
