// SPDX-License-Identifier: MIT
// prodeb — the report writers (tables, CSV, plots, montages, the training plot): what the tool and
// the benchmarks print and write. Not part of the library proper: no library header includes these,
// and neither single header contains them.
#pragma once

#include "prodeb/report/bitmap_font.hpp"
#include "prodeb/report/colour_tables.hpp"
#include "prodeb/report/csv.hpp"
#include "prodeb/report/markdown_table.hpp"
#include "prodeb/report/montage.hpp"
#include "prodeb/report/svg_plot.hpp"
#include "prodeb/report/training_plot.hpp"
