// SPDX-License-Identifier: MIT
// Cost of scenes composed from stages (docs/design.md §3: "a stage it does not use costs nothing") and the
// scene sampler's throughput (docs/design.md §6).
//
//   bench_scene [IMAGE_DIR DEPTH_DIR]
//
// Scenes at 256×256 and 1024×768 (median of repeated runs, 1 and 2 threads): attenuation only,
// defocus + attenuation (= ForwardModel), defocus + subsurface + attenuation + noise, and
// defocus + attenuation with identity parameters (both stages skipped at run time). The depth map
// is a smooth random surface spanning [0, 255], focus at its median (σ in [0, ~1.5] px).
// Sampler: samples/s drawing batches of 32 with SceneSampler::batch, 128×128 and 256×256 crops,
// from the given folders or, without arguments, from synthetic 512×384 images and depth maps
// written to a temporary folder. Wall-time medians; with one thread also the CPU time of the
// calling thread (robust against a loaded machine). Sampler rates are wall time.
#include "bench_common.hpp"

#include <prodeb/prodeb.hpp>
#include <prodeb/scene/sampler.hpp>
#include <prodeb/scene/scene.hpp>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <chrono>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

using namespace prodeb;

namespace {

Image texture(std::size_t h, std::size_t w, std::uint32_t seed) {
    std::mt19937 g(seed);
    Image img(h, w);
    for (std::size_t i = 0; i < img.size(); ++i) img[i] = static_cast<float>(g() >> 8) / 16777216.0f;
    return img;
}

struct Row {
    const char* name;
    std::function<void()> run;
    double ms[2];  // wall time, 1 and 2 threads
    double cpu_ms; // CPU time of the calling thread, 1 thread
};

double thread_cpu_ms() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e3 * double(ts.tv_sec) + 1e-6 * double(ts.tv_nsec);
}

// Medians of `reps` runs per row, the rows interleaved run by run so that a change in the machine's
// load during the measurement affects every row alike. With one thread all work runs on the calling
// thread, so its CPU time is also reported: unlike wall time it leaves out the time the process
// waits for a core on a loaded machine.
void time_rows(std::vector<Row>& rows, int reps) {
    for (std::size_t t : {1u, 2u}) {
        set_num_threads(t);
        std::vector<std::vector<double>> wall(rows.size()), cpu(rows.size());
        for (Row& r : rows) r.run();  // warm-up
        for (int k = 0; k < reps; ++k)
            for (std::size_t q = 0; q < rows.size(); ++q) {
                const double c0 = thread_cpu_ms();
                const auto a = std::chrono::steady_clock::now();
                rows[q].run();
                wall[q].push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
                cpu[q].push_back(thread_cpu_ms() - c0);
            }
        for (std::size_t q = 0; q < rows.size(); ++q) {
            rows[q].ms[t - 1] = median(wall[q]);
            if (t == 1) rows[q].cpu_ms = median(cpu[q]);
        }
    }
}

void scene_table(std::size_t h, std::size_t w) {
    SceneRng rng(7);
    ProceduralDepthOptions full;
    full.min_span = 255.0;
    const Image depth = procedural_depth(DepthShape::random_field, {h, w}, rng, full);
    const double focus = median(depth);
    const Image x = texture(h, w, 3);
    const int reps = h * w > 300000 ? 9 : 21;

    Scene<Attenuation> a;
    a.set_from_depth(depth, focus);
    Scene<Defocus, Attenuation> da;
    da.set_from_depth(depth, focus);
    Scene<Defocus, Subsurface, Attenuation, Noise> dsan;
    dsan.set_from_depth(depth, focus);
    dsan.stage<Subsurface>().set_fraction(0.3);
    dsan.stage<Noise>().set(0.01, 1);
    Scene<Defocus, Attenuation> skipped;
    skipped.stage<Defocus>().set_sigma(Image(h, w, 0.0f));
    skipped.stage<Attenuation>().set(Image(h, w, 1.0f));
    const ForwardModel F = forward_model_from_depth(depth, focus);

    Image o1, o2, o3, o4, o5;
    std::vector<Row> rows;
    rows.push_back({"Scene<Attenuation>", [&] { a.apply(x, o1); }, {0, 0}, 0});
    rows.push_back({"Scene<Defocus, Attenuation>", [&] { da.apply(x, o2); }, {0, 0}, 0});
    rows.push_back({"Scene<Defocus, Subsurface, Attenuation, Noise>", [&] { dsan.apply(x, o3); }, {0, 0}, 0});
    rows.push_back({"Scene<Defocus, Attenuation>, identity params", [&] { skipped.apply(x, o4); }, {0, 0}, 0});
    rows.push_back({"ForwardModel::apply (reference)", [&] { F.apply(x, o5); }, {0, 0}, 0});
    time_rows(rows, reps);
    const auto [slo, shi] = std::minmax_element(da.stage<Defocus>().sigma().data(), da.stage<Defocus>().sigma().data() + h * w);
    std::printf("\n%zux%zu (sigma %.2f..%.2f px, subsurface profile sigma 1/3/8 px, f = 0.3), median ms:\n", w, h, double(*slo), double(*shi));
    std::printf("  %-48s %10s %10s %12s %13s\n", "scene", "1 thread", "2 threads", "1 thr. CPU", "CPU vs D+A");
    for (const Row& r : rows)
        std::printf("  %-48s %10.3f %10.3f %12.3f %12.1f%%\n", r.name, r.ms[0], r.ms[1], r.cpu_ms, 100.0 * r.cpu_ms / rows[1].cpu_ms);
}

void sampler_table(const std::string& images, const std::string& depths, const char* source) {
    std::printf("\nSceneSampler throughput (%s; batches of 32, exact blur, noise + default options):\n", source);
    std::printf("  %-12s %14s %14s\n", "crop", "1 thread /s", "2 threads /s");
    for (std::size_t c : {128u, 256u}) {
        SamplerOptions o;
        o.crop = {c, c};
        o.seed = 1;
        const SceneSampler s(images, depths, o);
        double rate[2];
        std::uint64_t next = 0;
        for (std::size_t t : {1u, 2u}) {
            set_num_threads(t);
            const double sec = bench::median_seconds([&] { (void)s.batch(next, 32); next += 32; }, 3);
            rate[t - 1] = 32.0 / sec;
        }
        std::printf("  %3zux%-8zu %14.1f %14.1f\n", c, c, rate[0], rate[1]);
    }
}

}  // namespace

int main(int argc, char** argv) {
    std::printf("bench_scene (%s kernels)\n", isa_name);
    scene_table(256, 256);
    scene_table(768, 1024);
    if (argc == 3) {
        sampler_table(argv[1], argv[2], "given folders");
    } else {
        namespace fs = std::filesystem;
        const fs::path dir = fs::temp_directory_path() / ("prodeb_bench_scene_" + std::to_string(std::random_device{}()));
        fs::create_directories(dir / "images");
        fs::create_directories(dir / "depths");
        for (int k = 0; k < 12; ++k) {
            Image img = texture(384, 512, std::uint32_t(k));
            write_image((dir / "images" / ("i" + std::to_string(k) + ".png")).string(), img);
        }
        for (int k = 0; k < 6; ++k) {
            SceneRng rng{static_cast<std::uint64_t>(k)};
            Image d = random_procedural_depth({384, 512}, rng);
            for (std::size_t i = 0; i < d.size(); ++i) d[i] /= 255.0f;
            write_image((dir / "depths" / ("d" + std::to_string(k) + ".png")).string(), d);
        }
        sampler_table((dir / "images").string(), (dir / "depths").string(), "12 synthetic 512x384 images, 6 depth maps");
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
    return 0;
}
