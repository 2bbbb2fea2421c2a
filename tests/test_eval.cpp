// SPDX-License-Identifier: MIT
// Tests of the evaluation harness (include/prodeb/eval/): statistics, scene lists, method lists,
// the writers (markdown, CSV, SVG), the montage, and a tiny end-to-end evaluation.
#include <doctest/doctest.h>

#include "prodeb/prodeb.hpp"
#include "prodeb/report.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace test_eval {  // one namespace per file: the suite is built as a unity build

using namespace prodeb;
using namespace prodeb::eval;
using namespace prodeb::report;

namespace {

// A smooth synthetic target with some edges: a gradient plus a bright square and a dark disc.
Image synthetic_target(std::size_t n, std::uint64_t seed) {
    SceneRng rng(seed);
    const double cx = rng.uniform(0.3, 0.7) * static_cast<double>(n), cy = rng.uniform(0.3, 0.7) * static_cast<double>(n);
    Image t(n, n);
    for (std::size_t y = 0; y < n; ++y)
        for (std::size_t x = 0; x < n; ++x) {
            double v = 0.3 + 0.4 * static_cast<double>(x) / static_cast<double>(n);
            if (x > n / 5 && x < n / 2 && y > n / 5 && y < n / 2) v = 0.95;
            if (std::hypot(static_cast<double>(x) - cx, static_cast<double>(y) - cy) < static_cast<double>(n) / 6) v = 0.05;
            t(y, x) = static_cast<float>(v);
        }
    return t;
}

// Checks that every element opened in an XML-ish text is closed in order (self-closing tags,
// the <?xml ...?> declaration and comments aside); returns the element counts by name.
std::map<std::string, int> check_balanced(const std::string& s) {
    std::vector<std::string> stack;
    std::map<std::string, int> count;
    std::size_t i = 0;
    while ((i = s.find('<', i)) != std::string::npos) {
        const std::size_t j = s.find('>', i);
        REQUIRE(j != std::string::npos);
        const std::string tag = s.substr(i + 1, j - i - 1);
        i = j + 1;
        REQUIRE(!tag.empty());
        if (tag[0] == '?' || tag[0] == '!') continue;
        if (tag[0] == '/') {
            REQUIRE(!stack.empty());
            CHECK(stack.back() == tag.substr(1));
            stack.pop_back();
            continue;
        }
        const std::string name = tag.substr(0, tag.find_first_of(" \t\n/"));
        ++count[name];
        if (tag.back() != '/') stack.push_back(name);
    }
    CHECK(stack.empty());
    return count;
}

EvalResult tiny_result() {
    EvalResult r;
    r.scenes = 2;
    r.height = r.width = 32;
    r.threads = {1, 2};
    r.noise_sigma = 0.01;
    r.target_scale = 0.75;
    r.plot_threads = 1;
    MethodSummary none;
    none.name = "none (uncompensated)";
    none.scenes = 2;
    none.psnr = 20.5;
    none.ssim = 0.81234;
    none.psnr_noisy = 20.25;
    none.ssim_noisy = 0.8;
    none.ms = {0.0123, 0.0456};
    MethodSummary zn;
    zn.name = "zhang-nayar (10 it)";
    zn.needs_calibration = true;
    zn.scenes = 2;
    zn.psnr = std::numeric_limits<double>::infinity();
    zn.ssim = 0.99;
    zn.psnr_noisy = 30.0;
    zn.ssim_noisy = 0.95;
    zn.ms = {212.0, 120.5};
    r.methods = {none, zn};
    r.calibration_ms = 28.5;
    r.series.push_back({"Zhang-Nayar & co", {{1.5, 25.0, 0.9, "1"}, {15.0, 28.0, 0.95, "10"}, {150.0, 30.0, 0.97, "100"}}, true});
    r.series.push_back({"none", {{0.0123, 20.5, 0.81, ""}}, false});
    r.series[0].points[2].show_label = false;  // in the CSV, not next to the marker
    return r;
}

}  // namespace

TEST_CASE("eval: mean, median and percentile") {
    const std::vector<double> odd{5, 1, 3}, even{4, 1, 3, 2};
    CHECK(mean(odd) == doctest::Approx(3.0));
    CHECK(median(odd) == 3.0);
    CHECK(median(even) == 2.5);
    CHECK(median(std::vector<double>{7}) == 7.0);
    // numpy.percentile([1,2,3,4], 25) = 1.75 (linear), 0 → min, 100 → max, 50 → median.
    CHECK(percentile(even, 25.0) == doctest::Approx(1.75));
    CHECK(percentile(even, 0.0) == 1.0);
    CHECK(percentile(even, 100.0) == 4.0);
    CHECK(percentile(even, 50.0) == median(even));
    CHECK_THROWS_AS(mean(std::vector<double>{}), std::invalid_argument);
    CHECK_THROWS_AS(median(std::vector<double>{}), std::invalid_argument);
    CHECK_THROWS_AS(median(std::vector<double>{1.0, std::nan("")}), std::domain_error);
    CHECK_THROWS_AS(percentile(even, 101.0), std::invalid_argument);
    // On an image: the 50th percentile is prodeb::median (the CLI's default focus).
    Image d(3, 5);
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = static_cast<float>((i * 37) % 11);
    CHECK(percentile(d, 50.0) == doctest::Approx(prodeb::median(d)));
}

TEST_CASE("eval: focus choices") {
    const FocusChoice a = parse_focus_choice("auto");
    CHECK(a.mode == FocusChoice::Mode::percentiles);
    CHECK(a.values == std::vector<double>{25.0, 50.0, 75.0});
    CHECK(parse_focus_choice("median").values == std::vector<double>{50.0});
    const FocusChoice f = parse_focus_choice("64,128.5,255");
    CHECK(f.mode == FocusChoice::Mode::fixed);
    CHECK(f.values == std::vector<double>{64.0, 128.5, 255.0});
    CHECK_THROWS_AS(parse_focus_choice("64,,128"), std::invalid_argument);
    CHECK_THROWS_AS(parse_focus_choice("300"), std::invalid_argument);
    CHECK_THROWS_AS(parse_focus_choice("middle"), std::invalid_argument);
    Image d(1, 5);
    for (std::size_t i = 0; i < 5; ++i) d[i] = static_cast<float>(10 * i);  // 0..40
    CHECK(focus_values(d, a) == std::vector<double>{10.0, 20.0, 30.0});
    CHECK(focus_values(d, f) == f.values);
}

TEST_CASE("eval: scene lists") {
    // Centre crop and the scale-up of a small image.
    Image img(40, 60);
    for (std::size_t y = 0; y < 40; ++y)
        for (std::size_t x = 0; x < 60; ++x) img(y, x) = static_cast<float>(y * 100 + x) / 10000.0f;
    const Image c = target_crop(img, 32, false, 0, 0);
    REQUIRE(c.extent() == Extent{32, 32});
    CHECK(c(0, 0) == img(4, 14));
    CHECK(c(31, 31) == img(35, 45));
    const Image r1 = target_crop(img, 32, true, 7, 3), r2 = target_crop(img, 32, true, 7, 3);
    CHECK(eval::detail::max_abs_difference(r1, r2) == 0.0);  // deterministic by seed and index
    CHECK(target_crop(img, 48, false, 0, 0).extent() == Extent{48, 48});  // scaled up first
    // Depth maps: the shorter side scaled to the crop, values stay in range.
    Image depth(64, 96, 0.0f);
    for (std::size_t x = 48; x < 96; ++x)
        for (std::size_t y = 0; y < 64; ++y) depth(y, x) = 255.0f;
    const Image df = depth_fit(depth, 32);
    REQUIRE(df.extent() == Extent{32, 32});
    for (std::size_t i = 0; i < df.size(); ++i) CHECK((df[i] >= 0.0f && df[i] <= 255.0f));
    CHECK(df(10, 0) == 0.0f);
    CHECK(df(10, 31) == 255.0f);
    CHECK_THROWS_AS(depth_fit(depth, 8), std::invalid_argument);

    const std::vector<NamedImage> proc = procedural_depths(2, 32, 11);
    REQUIRE(proc.size() == 2 * depth_shapes.size());
    CHECK(proc[0].name == "procedural:tilted_plane#0");
    CHECK(proc[1].name == "procedural:tilted_plane#1");
    CHECK(eval::detail::max_abs_difference(proc[3].image, procedural_depths(2, 32, 11)[3].image) == 0.0);

    std::vector<NamedImage> targets{{"a", synthetic_target(32, 1)}, {"b", synthetic_target(32, 2)}};
    const SceneSet set = make_scene_set(targets, proc, FocusChoice::automatic());
    CHECK(set.scenes.size() == 2 * proc.size() * 3);
    CHECK(set.scenes[1].target == 0);
    CHECK(set.scenes[1].depth == 0);
    CHECK(set.scenes[1].focus == doctest::Approx(percentile(proc[0].image, 50.0)));
    CHECK(set.describe(set.scenes[0]).find("a x procedural:tilted_plane#0, focus ") == 0);
    CHECK_THROWS_AS(make_scene_set(targets, {}, FocusChoice::automatic()), std::invalid_argument);
    std::vector<NamedImage> odd{{"small", Image(16, 16)}};
    CHECK_THROWS_AS(make_scene_set(odd, proc, FocusChoice::automatic()), std::invalid_argument);
}

TEST_CASE("eval: folders without images are clear errors") {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / ("prodeb_test_eval_empty_" + std::to_string(std::hash<std::string>{}(__FILE__) % 100000));
    fs::remove_all(dir);
    fs::create_directories(dir);
    {
        std::FILE* f = std::fopen((dir / "notes.txt").string().c_str(), "wb");
        REQUIRE(f);
        std::fputs("not an image", f);
        std::fclose(f);
    }
    try {
        list_image_files(dir.string(), "image folder");
        FAIL("expected an error");
    } catch (const std::runtime_error& e) {
        CHECK(std::string(e.what()).find("has no image files") != std::string::npos);
    }
    CHECK_THROWS_AS(list_image_files((dir / "missing").string()), std::runtime_error);
    CHECK_THROWS_AS(list_image_files((dir / "notes.txt").string()), std::runtime_error);
    CHECK_THROWS_AS(load_scene_set(dir.string(), "", SceneListOptions{}), std::runtime_error);
    // Image files are listed sorted, hidden files and other extensions skipped.
    write_image((dir / "b.png").string(), Image(20, 20, 0.5f));
    write_image((dir / "A.PGM").string(), Image(20, 20, 0.25f));
    write_image((dir / ".hidden.png").string(), Image(20, 20, 0.25f));
    const auto files = list_image_files(dir.string());
    REQUIRE(files.size() == 2);
    CHECK(files[0].filename() == "A.PGM");
    CHECK(files[1].filename() == "b.png");
    SceneListOptions so;
    so.crop = 16;
    so.procedural_per_shape = 1;
    so.focus = FocusChoice::median_only();
    const SceneSet set = load_scene_set(dir.string(), "", so);
    CHECK(set.targets.size() == 2);
    CHECK(set.scenes.size() == 2 * depth_shapes.size());
    so.procedural_per_shape = 0;
    CHECK_THROWS_AS(load_scene_set(dir.string(), "", so), std::invalid_argument);  // no depth map at all
    fs::remove_all(dir);
}

TEST_CASE("eval: the training/validation split is the scene sampler's") {
    namespace fs = std::filesystem;
    const fs::path root = fs::temp_directory_path() / ("prodeb_test_eval_split_" + std::to_string(std::hash<std::string>{}(__FILE__) % 100000));
    fs::remove_all(root);
    fs::create_directories(root / "img");
    fs::create_directories(root / "dep");
    for (int i = 0; i < 12; ++i) {
        char img_name[16], dep_name[16];
        std::snprintf(img_name, sizeof img_name, "i%02d.png", i);
        std::snprintf(dep_name, sizeof dep_name, "d%02d.png", i);
        write_image((root / "img" / img_name).string(), Image(20, 20, 0.04f * float(i + 1)));
        write_image((root / "dep" / dep_name).string(), Image(20, 20, 0.05f * float(i + 1)));
    }
    SamplerOptions sam;
    sam.crop = {16, 16};
    sam.validation_every = 5;
    const SceneSampler sampler((root / "img").string(), (root / "dep").string(), sam);
    SceneListOptions so;
    so.crop = 16;
    so.focus = FocusChoice::median_only();
    so.validation_every = 5;
    so.split = SceneListOptions::Split::validation;
    const SceneSet val = load_scene_set((root / "img").string(), (root / "dep").string(), so);
    REQUIRE(val.targets.size() == sampler.image_files(Split::validation).size());
    REQUIRE(val.depths.size() == sampler.depth_files(Split::validation).size());
    CHECK(val.targets.size() == 2);  // positions 4 and 9
    for (std::size_t k = 0; k < val.targets.size(); ++k) {
        CHECK(val.targets[k].name == sampler.image_files(Split::validation)[k]);
        CHECK(val.depths[k].name == sampler.depth_files(Split::validation)[k]);
    }
    so.split = SceneListOptions::Split::training;
    const SceneSet train = load_scene_set((root / "img").string(), (root / "dep").string(), so);
    CHECK(train.targets.size() == 10);
    CHECK(train.targets.front().name == sampler.image_files(Split::training).front());
    so.validation_every = 20;  // nothing at position 19: the validation split is empty
    so.split = SceneListOptions::Split::validation;
    CHECK_THROWS_AS(load_scene_set((root / "img").string(), (root / "dep").string(), so), std::runtime_error);
    so.validation_every = 0;
    CHECK_THROWS_AS(load_scene_set((root / "img").string(), (root / "dep").string(), so), std::invalid_argument);
    fs::remove_all(root);
}

TEST_CASE("eval: method lists") {
    std::vector<std::string> notes;
    const auto m = parse_method_list("none,closed-form,zhang-nayar,zhang-nayar:20,upper-limit:50,wiener,wiener:0.001,prodebnet", {}, {}, &notes);
    REQUIRE(m.size() == 7);
    CHECK(m[0].kind == MethodKind::none);
    CHECK(!m[0].needs_calibration());
    CHECK(m[1].kind == MethodKind::closed_form);
    CHECK(m[2].iterations == 10);
    CHECK(m[2].name == "zhang-nayar (10 it)");
    CHECK(m[3].iterations == 20);
    CHECK(m[4].iterations == 50);
    CHECK(m[5].wiener.K == 0.01);
    CHECK(m[5].wiener.tile == 64);
    CHECK(m[6].wiener.K == 0.001);
    CHECK(m[6].needs_calibration());
    REQUIRE(notes.size() == 1);  // prodebnet without a model: skipped with a note
    CHECK(notes[0].find("skipping prodebnet") != std::string::npos);

    std::vector<NetworkModel> nets(2);
    nets[0].name = "prodebnet-C8";
    nets[0].width = 8;
    nets[1].name = "prodebnet-C16";
    nets[1].width = 16;
    const auto n = parse_method_list("prodebnet", nets);
    REQUIRE(n.size() == 2);
    CHECK(n[1].kind == MethodKind::network);
    CHECK(n[1].network == 1);
    CHECK(n[1].network_width == 16);
    CHECK(!n[1].needs_calibration());

    for (const char* bad : {"", "nothing", "none,,wiener", "none,none", "zhang-nayar:x", "zhang-nayar:-1", "wiener:-1", "none:3", "prodebnet"}) {
        CAPTURE(bad);
        CHECK_THROWS_AS(parse_method_list(bad, {}), std::invalid_argument);
    }
    try {
        parse_method_list("none,zhang", {});
        FAIL("expected an error");
    } catch (const std::invalid_argument& e) {
        CHECK(std::string(e.what()).find("unknown method 'zhang'") != std::string::npos);
    }
}

TEST_CASE("eval: markdown table") {
    const std::string t = markdown_table({"a", "long header"}, {{"x|y", "1.5"}, {"z", "10"}}, {false, true});
    CHECK(t ==
          "| a    | long header |\n"
          "| ---- | ----------: |\n"
          "| x\\|y |         1.5 |\n"
          "| z    |          10 |\n");
    CHECK_THROWS_AS(markdown_table({"a", "b"}, {{"only one"}}), std::invalid_argument);
    CHECK(fixed(std::nan(""), 2) == "n/a");
    CHECK(fixed(std::numeric_limits<double>::infinity(), 2) == "inf");
    CHECK(milliseconds(0.01234) == "0.012");
    CHECK(milliseconds(3.4567) == "3.46");
    CHECK(milliseconds(212.4) == "212");

    const std::string e = format_eval_table(tiny_result());
    CHECK(e.find("2 scenes of 32x32 px") != std::string::npos);
    CHECK(e.find("N(0, 0.01^2)") != std::string::npos);  // what "+noise" means
    CHECK(e.find("| method               |  PSNR |   SSIM | PSNR +noise | SSIM +noise | ms, 1 thread | ms, 2 threads | calib. ms |") != std::string::npos);
    CHECK(e.find("| none (uncompensated) | 20.50 | 0.8123 |       20.25 |      0.8000 |        0.012 |         0.046 |         - |") !=
          std::string::npos);
    CHECK(e.find("| zhang-nayar (10 it)  |   inf | 0.9900 |       30.00 |      0.9500 |          212 |           120 |      28.5 |") !=
          std::string::npos);
    CHECK(e.find("Blur family") == std::string::npos);
    EvalResult pill = tiny_result();
    pill.blur = "pillbox";
    CHECK(format_eval_table(pill).find("Blur family pillbox: F is the surface's true blur") != std::string::npos);
}

TEST_CASE("eval: CSV") {
    CHECK(csv_field("plain") == "plain");
    CHECK(csv_field("a,b") == "\"a,b\"");
    CHECK(csv_field("say \"hi\"") == "\"say \"\"hi\"\"\"");
    CHECK(csv_number(std::nan("")) == "");
    CHECK(csv_number(std::numeric_limits<double>::infinity()) == "inf");
    CHECK(csv_number(0.1) == "0.1");
    const std::string c = format_csv(tiny_result());
    const std::string expected =
        "kind,name,label,scenes,psnr_db,ssim,psnr_db_noisy,ssim_noisy,ms_1_thread,ms_2_threads,calibration_ms,noise_sigma,target_scale,blur\n"
        "method,none (uncompensated),,2,20.5,0.81234,20.25,0.8,0.0123,0.0456,,0.01,0.75,gauss\n"
        "method,zhang-nayar (10 it),,2,inf,0.99,30,0.95,212,120.5,28.5,0.01,0.75,gauss\n"
        "plot,Zhang-Nayar & co,1,2,25,0.9,,,1.5,,,0.01,0.75,gauss\n"
        "plot,Zhang-Nayar & co,10,2,28,0.95,,,15,,,0.01,0.75,gauss\n"
        "plot,Zhang-Nayar & co,100,2,30,0.97,,,150,,,0.01,0.75,gauss\n"
        "plot,none,,2,20.5,0.81,,,0.0123,,,0.01,0.75,gauss\n";
    CHECK(c == expected);
    // a second family's rows, appended to the same columns
    EvalResult other = tiny_result();
    other.blur = "pillbox";
    const std::string rows = format_csv(other, false);
    CHECK(rows.rfind("method,none (uncompensated),", 0) == 0);
    CHECK(rows.find(",0.75,pillbox\n") != std::string::npos);
}

TEST_CASE("eval: SVG plot") {
    const EvalResult r = tiny_result();
    const std::string svg = render_svg_plot(r.series);
    CHECK(svg.rfind("<?xml", 0) == 0);
    const auto count = check_balanced(svg);
    CHECK(count.at("svg") == 1);
    CHECK(count.at("polyline") == 2);  // the connected series, once per panel
    CHECK(svg.find("Zhang-Nayar &amp; co") != std::string::npos);  // names escaped
    CHECK(svg.find("Zhang-Nayar & co") == std::string::npos);
    CHECK(svg.find(">none</text>") != std::string::npos);
    CHECK(svg.find(">10</text>") != std::string::npos);  // a point label (and a tick label)
    CHECK(svg.find("font-size=\"10\" fill=\"#1f77b4\">1</text>") != std::string::npos);  // the label of point 1
    CHECK(svg.find("fill=\"#1f77b4\">100</text>") == std::string::npos);  // point 3's label is hidden
    // Log time axis from 0.01 to 1000 ms: a labelled tick per decade, minor ticks in between.
    for (const char* lab : {">0.01<", ">0.1<", ">1<", ">10<", ">100<", ">1000<"}) {
        CAPTURE(lab);
        CHECK(svg.find(lab) != std::string::npos);
    }
    CHECK(svg.find(">10000<") == std::string::npos);
    CHECK(svg.find("class=\"minor-tick\"") != std::string::npos);
    CHECK(svg.find("log scale") != std::string::npos);
    CHECK(svg.find("PSNR (dB)") != std::string::npos);
    CHECK(svg.find("SSIM") != std::string::npos);
    CHECK(svg.find("nan") == std::string::npos);
    // Points without a plottable time are left out; nothing plottable at all is an error.
    CHECK_THROWS_AS(render_svg_plot({{"x", {{0.0, 1.0, 0.5, ""}}, false}}), std::invalid_argument);
    CHECK_THROWS_AS(render_svg_plot({}), std::invalid_argument);
    CHECK(report::detail::nice_step(0.9, 6) == doctest::Approx(0.2));
    CHECK(report::detail::nice_step(7.0, 6) == doctest::Approx(2.0));
    CHECK(report::detail::decade_label(-2) == "0.01");
    CHECK(report::detail::decade_label(7) == "1e+7");
}

TEST_CASE("eval: a linear x axis (the training plot) and the training log's curves") {
    const std::string log =
        "step,loss,projection_ssim,grad_norm,val_psnr,val_ssim,val_psnr_uncompensated,val_ssim_uncompensated,seconds\n"
        "1,0.5,0.9,0.1,,,,,1.0\n"
        "250,0.4,0.91,0.1,30.5,0.93,26.0,0.90,100\n"
        "251,0.4,0.91,0.1,,,,,101\n"
        "500,0.3,0.92,0.1,32.25,0.95,26.0,0.90,200\n"
        "750,0.3,0.92,0.1,33.0,0.955,26.0,0.90,300\n";
    const auto series = training_plot_series(log);
    REQUIRE(series.size() == 2);
    REQUIRE(series[0].points.size() == 3);
    CHECK(series[0].points[1].ms == 500.0);
    CHECK(series[0].points[1].psnr == 32.25);
    CHECK(series[1].points[2].ssim == 0.90);
    const std::string svg = render_training_plot(log, "run");
    check_balanced(svg);
    CHECK(svg.find("training step") != std::string::npos);
    CHECK(svg.find("log scale") == std::string::npos);
    CHECK(svg.find("class=\"minor-tick\"") == std::string::npos);
    for (const char* lab : {">200<", ">400<", ">600<", ">800<"}) {
        CAPTURE(lab);
        CHECK(svg.find(lab) != std::string::npos);
    }
    CHECK_THROWS_AS(training_plot_series("step,loss\n1,2\n"), std::invalid_argument);   // no validation columns
    CHECK_THROWS_AS(render_training_plot(log.substr(0, log.find("250,")), "x"), std::invalid_argument);  // no validation row
}

TEST_CASE("eval: montage") {
    const Image a(4, 3, 0.25f), b(4, 3, 0.5f);
    const Image m = montage({&a, &b}, 1.0f);
    REQUIRE(m.extent() == Extent{4, 7});
    CHECK(m(2, 0) == 0.25f);
    CHECK(m(2, 2) == 0.25f);
    CHECK(m(2, 3) == 1.0f);  // the separator
    CHECK(m(2, 4) == 0.5f);
    CHECK(m(3, 6) == 0.5f);
    const Image c(3, 3);
    CHECK_THROWS_AS(montage({&a, &c}), std::invalid_argument);
    CHECK_THROWS_AS(montage({}), std::invalid_argument);
}

TEST_CASE("eval: networks join the plot series they name, each point by width (one series per precision)") {
    Image depth(24, 24, 128.0f);
    std::vector<NamedImage> targets{{"t", synthetic_target(24, 1)}};
    const SceneSet set = make_scene_set(targets, {{"flat", depth}}, FocusChoice::fixed_values({0.0}));
    std::vector<NetworkModel> nets(4);
    const auto clip = [](const Image&, const Image& r) {
        Image p(r.extent());
        for (std::size_t i = 0; i < r.size(); ++i) p[i] = std::min(1.0f, std::max(0.0f, r[i]));
        return p;
    };
    const char* series[] = {"ProDebNet fp32", "ProDebNet int8", "ProDebNet fp32", "ProDebNet int8"};
    const std::size_t widths[] = {16, 16, 8, 8};
    for (std::size_t k = 0; k < nets.size(); ++k) nets[k] = {"net" + std::to_string(k), widths[k], series[k], clip};
    EvalOptions o;
    o.threads = {1};
    o.repeats = 1;
    o.calibration = false;
    const EvalResult r = evaluate(set, parse_method_list("prodebnet", nets), nets, o);
    REQUIRE(r.series.size() == 2);
    CHECK(r.series[0].name == "ProDebNet fp32");  // in the order the networks are listed
    CHECK(r.series[1].name == "ProDebNet int8");
    for (const PlotSeries& s : r.series) {
        CHECK(s.connected);
        REQUIRE(s.points.size() == 2);
        CHECK(s.points[0].label == "C=8");  // by width
        CHECK(s.points[1].label == "C=16");
    }
    // Unnamed, every network joins the one series "ProDebNet".
    for (NetworkModel& n : nets) n.series = NetworkModel{}.series;
    const EvalResult one = evaluate(set, parse_method_list("prodebnet", nets), nets, o);
    REQUIRE(one.series.size() == 1);
    CHECK(one.series[0].name == "ProDebNet");
    CHECK(one.series[0].points.size() == 4);
}

TEST_CASE("eval: a method returning P outside [0, 1] is an error") {
    const Image t = synthetic_target(16, 3);
    const ForwardModel F(Image(16, 16, 1.0f), Image(16, 16, 0.9f));
    std::vector<NetworkModel> nets(1);
    nets[0].name = "bad";
    nets[0].run = [](const Image& target, const Image&) { return Image(target.extent(), 1.5f); };
    const auto specs = parse_method_list("prodebnet", nets);
    CHECK_THROWS_AS(run_method(specs[0], MethodInputs{t, t, F, t}, nets), std::runtime_error);
}

TEST_CASE("eval: end to end on two 32x32 scenes") {
    // Two targets, one depth map with strong blur (sigma up to 3 px) and the median focus.
    Image depth(32, 32);
    for (std::size_t y = 0; y < 32; ++y)
        for (std::size_t x = 0; x < 32; ++x) depth(y, x) = static_cast<float>(255.0 * static_cast<double>(x) / 31.0);
    std::vector<NamedImage> targets{{"t1", synthetic_target(32, 1)}, {"t2", synthetic_target(32, 2)}};
    const SceneSet set = make_scene_set(targets, {{"ramp", depth}}, FocusChoice::fixed_values({0.0}));
    REQUIRE(set.scenes.size() == 2);

    // A stand-in network: P = clip(R), so the noisy observation reaches its "+noise" numbers.
    std::vector<NetworkModel> nets(1);
    int calls = 0;
    nets[0].name = "fake-net";
    nets[0].width = 8;
    nets[0].run = [&calls](const Image&, const Image& r) {
        ++calls;
        Image p(r.extent());
        for (std::size_t i = 0; i < r.size(); ++i) p[i] = std::min(1.0f, std::max(0.0f, r[i]));
        return p;
    };
    const auto methods = parse_method_list("none,zhang-nayar,wiener,prodebnet", nets);
    EvalOptions o;
    o.threads = {1, 2};
    o.repeats = 2;
    o.noise_sigma = 0.02;
    o.seed = 5;
    o.sweeps = true;
    o.zhang_nayar_sweep = {1, 5};
    o.wiener_sweep = {1e-3, 1e-2};
    o.wiener_tile = 16;
    int events = 0;
    o.progress = [&events](const ProgressEvent& e) {
        CHECK(e.scenes == 2);
        ++events;
    };
    const EvalResult r = evaluate(set, methods, nets, o);
    REQUIRE(r.methods.size() == 4);
    CHECK(r.scenes == 2);
    CHECK(events > 0);
    CHECK(calls == 2 * (2 * 2 + 1));  // per scene: 2 threads × 2 repeats + the noisy run (no prodebnet+zn: no refinement sweep)
    for (const MethodSummary& m : r.methods) {
        CAPTURE(m.name);
        CHECK(m.scenes == 2);
        CHECK(std::isfinite(m.psnr));
        CHECK(std::isfinite(m.ssim));
        CHECK(std::isfinite(m.psnr_noisy));
        CHECK(std::isfinite(m.ssim_noisy));
        REQUIRE(m.ms.size() == 2);
        CHECK(m.ms[0] >= 0.0);
        CHECK(m.max_thread_difference == 0.0);  // P independent of the thread count
        CHECK(m.psnr_noisy < m.psnr);           // noise only hurts
    }
    const MethodSummary &none = r.methods[0], &zn = r.methods[1], &wiener = r.methods[2];
    CHECK(zn.psnr > none.psnr + 1.0);
    CHECK(zn.ssim > none.ssim);
    CHECK(wiener.psnr > none.psnr);
    CHECK(!none.needs_calibration);
    CHECK(zn.needs_calibration);
    // 32x32 is too small for the 17x17 dot pattern: the calibration time is missing, with a note.
    CHECK(std::isnan(r.calibration_ms));
    CHECK(r.calibration_failures == 2);
    REQUIRE(!r.notes.empty());
    CHECK(r.notes[0].find("calibration failed on scene 1") == 0);
    // Plot: the two sweeps, the network, the single point of none (a refinement curve only with prodebnet+zn).
    REQUIRE(r.series.size() == 4);
    CHECK(r.series[0].points.size() == 2);
    CHECK(r.series[0].points[1].psnr > r.series[0].points[0].psnr);  // 5 iterations beat 1
    CHECK(r.series[1].points.size() == 2);
    CHECK(r.series[2].name == "ProDebNet");
    CHECK(r.series[3].name == none.name);
    CHECK(!r.series[3].connected);
    check_balanced(render_svg_plot(r.series));

    // Deterministic by seed (times aside); another seed changes the noisy numbers only.
    o.progress = nullptr;
    o.sweeps = false;
    o.repeats = 1;
    const EvalResult again = evaluate(set, methods, nets, o);
    for (std::size_t k = 0; k < r.methods.size(); ++k) {
        CHECK(again.methods[k].psnr == r.methods[k].psnr);
        CHECK(again.methods[k].ssim_noisy == r.methods[k].ssim_noisy);
    }
    o.seed = 6;
    const EvalResult other = evaluate(set, methods, nets, o);
    CHECK(other.methods[1].psnr == r.methods[1].psnr);
    CHECK(other.methods[1].psnr_noisy != r.methods[1].psnr_noisy);

    // Bad options are clear errors.
    EvalOptions bad = o;
    bad.threads = {};
    CHECK_THROWS_AS(evaluate(set, methods, nets, bad), std::invalid_argument);
    bad = o;
    bad.repeats = 0;
    CHECK_THROWS_AS(evaluate(set, methods, nets, bad), std::invalid_argument);
    bad = o;
    bad.noise_sigma = -1.0;
    CHECK_THROWS_AS(evaluate(set, methods, nets, bad), std::invalid_argument);
}

TEST_CASE("eval: a blur family is the true F; the classical methods keep the Gaussian one") {
    Image depth(40, 40);
    for (std::size_t y = 0; y < 40; ++y)
        for (std::size_t x = 0; x < 40; ++x) depth(y, x) = static_cast<float>(255.0 * static_cast<double>(x) / 39.0);
    const SceneSet set = make_scene_set({{"t1", synthetic_target(40, 1)}}, {{"ramp", depth}}, FocusChoice::fixed_values({0.0}));
    // The stand-in network returns its observation R, so its score shows which F made R.
    std::vector<Image> seen;
    std::vector<NetworkModel> nets(1);
    nets[0].name = "echo";
    nets[0].width = 8;
    nets[0].run = [&seen](const Image&, const Image& r) {
        seen.push_back(r);
        Image p(r.extent());
        for (std::size_t i = 0; i < r.size(); ++i) p[i] = std::min(1.0f, std::max(0.0f, r[i]));
        return p;
    };
    const auto methods = parse_method_list("none,zhang-nayar,prodebnet", nets);
    EvalOptions o;
    o.threads = {1};
    o.repeats = 1;
    o.noise_sigma = 0.0;
    o.calibration = false;
    o.params.blur_gain = 8.0;
    const EvalResult g = evaluate(set, methods, nets, o);
    const Image r_gauss = seen.front();
    seen.clear();
    o.blur = blur_model(BlurFamily::pillbox);
    o.blur_name = "pillbox";
    const EvalResult p = evaluate(set, methods, nets, o);
    CHECK(g.blur == "gauss");
    CHECK(p.blur == "pillbox");
    // R came from the pillbox F ...
    const ForwardModel F = forward_model_from_depth(depth, 0.0, o.params);
    const SurfaceScene S = surface_scene(F.sigma(), F.attenuation(), o.blur);
    const Image t = set.targets[0].image;
    const Image r_pill = S.apply_model(t);
    double d_pill = 0.0, d_gauss = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        d_pill = std::max(d_pill, double(std::fabs(seen.front()[i] - r_pill[i])));
        d_gauss = std::max(d_gauss, double(std::fabs(r_gauss[i] - F.apply(t)[i])));
    }
    CHECK(d_pill == 0.0);
    CHECK(d_gauss == 0.0);
    // ... and scores every method: the same P (none, Zhang-Nayar on the Gaussian F) scores differently.
    CHECK(p.methods[0].psnr != g.methods[0].psnr);
    CHECK(p.methods[1].psnr != g.methods[1].psnr);
    CHECK(p.methods[1].psnr < g.methods[1].psnr);  // the classical method's model is now wrong
    o.blur.shape.aspect = -1.0;
    o.blur.shape.kind = BlurKind::elliptical;
    CHECK_THROWS_AS(evaluate(set, methods, nets, o), std::invalid_argument);
}

TEST_CASE("eval: network + refinement (prodebnet+zn): a row, a curve, and the iterations to the upper limit") {
    Image depth(32, 32);
    for (std::size_t y = 0; y < 32; ++y)
        for (std::size_t x = 0; x < 32; ++x) depth(y, x) = static_cast<float>(255.0 * static_cast<double>(y) / 31.0);
    const SceneSet set = make_scene_set({{"t1", synthetic_target(32, 3)}}, {{"ramp", depth}}, FocusChoice::fixed_values({128.0}));
    std::vector<NetworkModel> nets(1);
    nets[0].name = "clip-net";
    nets[0].width = 8;
    nets[0].run = [](const Image& t, const Image&) {  // a crude "network": P = clip(T)
        Image p(t.extent());
        for (std::size_t i = 0; i < t.size(); ++i) p[i] = std::min(1.0f, std::max(0.0f, t[i]));
        return p;
    };
    const auto methods = parse_method_list("zhang-nayar:5,upper-limit,prodebnet,prodebnet+zn:5", nets);
    REQUIRE(methods.size() == 4);
    CHECK(methods[3].kind == MethodKind::network_refined);
    CHECK(methods[3].name == "clip-net + zhang-nayar (5 it)");
    CHECK(methods[3].needs_calibration());
    EvalOptions o;
    o.threads = {1};
    o.repeats = 1;
    o.calibration = false;
    o.sweeps = true;
    o.zhang_nayar_sweep = {1, 5, 400};
    o.wiener_sweep = {};
    const EvalResult r = evaluate(set, methods, nets, o);
    CHECK(r.methods[3].psnr > r.methods[2].psnr);           // refinement improves the network's P
    CHECK(r.methods[3].psnr <= r.methods[1].psnr + 0.05);   // and stays below the optimum
    std::size_t reached = 0;
    for (const std::string& n : r.notes)
        if (n.find("within 0.5 dB of the upper limit") != std::string::npos) {
            ++reached;
            CHECK((n.find("cold start") != std::string::npos || n.find("warm-started from clip-net") != std::string::npos));
        }
    CHECK(reached == 2);
    bool curve = false;  // the warm-started curve, one point per sweep count, rising
    for (const auto& sr : r.series)
        if (sr.name == "ProDebNet C=8 + Zhang-Nayar (1-400 it)") {
            curve = true;
            REQUIRE(sr.points.size() == 3);
            CHECK(sr.points[1].psnr > sr.points[0].psnr);
        }
    CHECK(curve);
    CHECK_THROWS_AS(parse_method_list("prodebnet+zn:x", nets), std::invalid_argument);
    std::vector<std::string> notes;
    CHECK_THROWS_AS(parse_method_list("prodebnet+zn", {}, {}, &notes), std::invalid_argument);  // nothing left to run
    CHECK(notes.size() == 1);
}

TEST_CASE("eval: calibration time on a scene large enough for the dot pattern") {
    Image depth(176, 176);
    for (std::size_t y = 0; y < 176; ++y)
        for (std::size_t x = 0; x < 176; ++x) depth(y, x) = static_cast<float>(255.0 * static_cast<double>(x + y) / 350.0);
    const SceneSet set = make_scene_set({{"t", synthetic_target(176, 4)}}, {{"ramp", depth}}, FocusChoice::median_only());
    EvalOptions o;
    o.threads = {1};
    o.repeats = 1;
    const EvalResult r = evaluate(set, parse_method_list("none,closed-form", {}), {}, o);
    CHECK(r.calibration_failures == 0);
    CHECK(std::isfinite(r.calibration_ms));
    CHECK(r.calibration_ms > 0.0);
    CHECK(r.methods[1].psnr > r.methods[0].psnr);  // closed form beats no compensation
    // Without a classical method nothing is calibrated.
    const EvalResult n = evaluate(set, parse_method_list("none", {}), {}, o);
    CHECK(std::isnan(n.calibration_ms));
    CHECK(n.calibration_failures == 0);
}
}  // namespace test_eval

namespace test_eval {
TEST_CASE("eval: scenes measured in ranges and joined (through bytes, as between processes) give the whole run's numbers") {
    Image depth(32, 32);
    for (std::size_t y = 0; y < 32; ++y)
        for (std::size_t x = 0; x < 32; ++x) depth(y, x) = static_cast<float>(255.0 * static_cast<double>(x + y) / 62.0);
    const SceneSet set = make_scene_set({{"t1", synthetic_target(32, 1)}, {"t2", synthetic_target(32, 2)}, {"t3", synthetic_target(32, 3)}},
                                        {{"ramp", depth}}, FocusChoice::fixed_values({0.0, 128.0}));
    REQUIRE(set.scenes.size() == 6);
    std::vector<NetworkModel> nets(1);
    nets[0].name = "clip-net";
    nets[0].width = 8;
    nets[0].run = [](const Image&, const Image& r) {
        Image p(r.extent());
        for (std::size_t i = 0; i < r.size(); ++i) p[i] = std::min(1.0f, std::max(0.0f, r[i]));
        return p;
    };
    const auto methods = parse_method_list("none,zhang-nayar:3,wiener,prodebnet+zn:2", nets);
    EvalOptions o;
    o.threads = {1, 2};
    o.repeats = 1;
    o.seed = 9;
    o.sweeps = true;
    o.zhang_nayar_sweep = {1, 3};
    o.wiener_sweep = {1e-2};
    o.wiener_tile = 16;
    const EvalResult whole = evaluate(set, methods, nets, o);
    for (const std::vector<std::size_t>& cuts : std::vector<std::vector<std::size_t>>{{0, 6}, {0, 2, 6}, {0, 1, 3, 3, 6}}) {
        CAPTURE(cuts.size());
        EvalSamples joined = measure_scenes(set, methods, nets, o, cuts[0], cuts[1]);
        for (std::size_t k = 1; k + 1 < cuts.size(); ++k) joined.append(from_bytes(to_bytes(measure_scenes(set, methods, nets, o, cuts[k], cuts[k + 1]))));
        const EvalResult r = summarise_evaluation(set, methods, nets, o, joined);
        REQUIRE(r.methods.size() == whole.methods.size());
        for (std::size_t m = 0; m < r.methods.size(); ++m) {  // quality: bit for bit; times: measured again
            CHECK(r.methods[m].psnr == whole.methods[m].psnr);
            CHECK(r.methods[m].ssim == whole.methods[m].ssim);
            CHECK(r.methods[m].psnr_noisy == whole.methods[m].psnr_noisy);
            CHECK(r.methods[m].ssim_noisy == whole.methods[m].ssim_noisy);
            CHECK(r.methods[m].scenes == 6);
            CHECK(r.methods[m].ms.size() == 2);
        }
        REQUIRE(r.series.size() == whole.series.size());
        for (std::size_t s = 0; s < r.series.size(); ++s)
            for (std::size_t k = 0; k < r.series[s].points.size(); ++k) CHECK(r.series[s].points[k].psnr == whole.series[s].points[k].psnr);
        CHECK(r.calibration_failures == whole.calibration_failures);
        CHECK(r.notes.size() == whole.notes.size());
    }
    CHECK_THROWS_AS(measure_scenes(set, methods, nets, o, 4, 7), std::invalid_argument);
    CHECK_THROWS_AS(summarise_evaluation(set, methods, nets, o, measure_scenes(set, methods, nets, o, 0, 5)), std::invalid_argument);
    auto bytes = to_bytes(measure_scenes(set, methods, nets, o, 0, 1));
    bytes.pop_back();
    CHECK_THROWS_AS(from_bytes(bytes), std::runtime_error);
}
}  // namespace test_eval
