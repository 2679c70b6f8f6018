// End to end: `graincal fit` on the bench logs (three file variants) writes fit.json with
// the documented keys and values that match truth.json; `graincal ranges` aggregates them;
// a log that cannot be fitted gets a message and a non-zero exit.
#include <string>
#include <unistd.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "data_formats/store/store.hpp"
#include "tests/test_data.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kBench = graincal::test::bench_data_dir().string() + "/";

int run(const std::string& args, const fs::path& out_file) {
  const std::string cmd = std::string(GRAINCAL_EXE) + " " + args + " > " + out_file.string() + " 2>&1";
  return std::system(cmd.c_str());
}

nlohmann::json load(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("graincal_test_fit_cli_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(FitCli, BenchLogsGiveDocumentedJsonMatchingTruth) {
  const fs::path out = fresh_dir("bench");
  std::string args = "fit";
  for (const char* n : {"LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv", "LBS-T02.csv", "LBS-T05.csv", "LBS-T10.csv"})
    args += " " + kBench + n;
  args += " --out " + out.string();
  ASSERT_EQ(run(args, out / "stdout.txt"), 0) << std::ifstream(out / "stdout.txt").rdbuf();
  const auto truth = load(kBench + "truth.json");
  for (const char* n : {"LBS-N01", "LBS-N02", "LBS-N03"}) {
    const auto j = load(out / (std::string(n) + ".fit.json"));
    const auto& t = truth[std::string(n) + ".csv"];
    EXPECT_EQ(j["test"], "normal");
    EXPECT_TRUE(j["converged"].get<bool>());
    for (const char* key : {"fit_window", "goodness", "provenance", "parameters"}) EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j["provenance"]["sha256"].get<std::string>().size(), 64u);
    const auto& E = j["parameters"]["E_Pa"];
    EXPECT_EQ(E["unit"], "Pa");
    EXPECT_NEAR(E["value"].get<double>() / t["E_Pa"].get<double>(), 1.0, 0.02) << n;
    EXPECT_LE(E["ci95"][0].get<double>(), E["value"].get<double>());
    EXPECT_GE(E["ci95"][1].get<double>(), E["value"].get<double>());
    EXPECT_NEAR(j["parameters"]["plastic_offset_m"]["value"].get<double>(), t["plastic_offset_m"].get<double>(),
                std::max(0.1 * t["plastic_offset_m"].get<double>(), 0.1e-6));
    EXPECT_TRUE(j["goodness"].contains("reduced_chi2"));
    EXPECT_TRUE(j["goodness"].contains("aic"));
  }
  for (const char* n : {"LBS-T02", "LBS-T05", "LBS-T10"}) {
    const auto j = load(out / (std::string(n) + ".fit.json"));
    const auto& t = truth[std::string(n) + ".csv"];
    EXPECT_EQ(j["test"], "tangential");
    EXPECT_NEAR(j["parameters"]["mu"]["value"].get<double>(), t["mu"].get<double>(), 0.005);
    EXPECT_NEAR(j["parameters"]["delta_slip_m"]["value"].get<double>() / t["delta_slip_m"].get<double>(), 1.0, 0.1);
    EXPECT_EQ(j["parameters"]["kt0_N_per_m"]["unit"], "N/m");
    EXPECT_TRUE(j["parameters"]["kt0_N_per_m"]["derived"].get<bool>());
  }
  EXPECT_EQ(load(out / "LBS-T10.fit.json")["legs"].size(), 2u);
  // one grain pair at 2, 5, 10 N
  bool found = false;
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().string().ends_with(".slip_scaling.json")) {
      found = true;
      EXPECT_EQ(load(e.path())["preferred"], "mindlin_2/3");
    }
  EXPECT_TRUE(found);

  // ranges over the folder
  ASSERT_EQ(run("ranges " + out.string(), out / "ranges.txt"), 0);
  const auto r = load(out / "ranges.json");
  const auto& E = r["parameters"]["E_Pa"];
  EXPECT_EQ(E["n"], 3);
  EXPECT_NEAR(E["min"].get<double>() / 51e9, 1.0, 0.02);
  EXPECT_NEAR(E["max"].get<double>() / 84e9, 1.0, 0.02);
  EXPECT_NEAR(E["median"].get<double>() / 62e9, 1.0, 0.02);
  EXPECT_EQ(r["parameters"]["mu"]["n"], 3);
}

TEST(FitCli, UnfittableLogGetsMessageAndNonZeroExit) {
  const fs::path out = fresh_dir("bad");
  // a normal test whose force never leaves zero
  std::ofstream log(out / "flat.csv");
  log << "# graincal-log: 1\n# test: normal\n# radius1_mm: 0.7\n# radius2_mm: 0.7\n# poisson: 0.12\n"
         "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N\n";
  for (int i = 0; i < 300; ++i) log << 0.5 * i << "," << 0.01 * i << ",0,0,0\n";
  log.close();
  EXPECT_NE(run("fit " + (out / "flat.csv").string() + " --out " + out.string(), out / "stdout.txt"), 0);
  std::ifstream txt(out / "stdout.txt");
  const std::string text((std::istreambuf_iterator<char>(txt)), {});
  EXPECT_NE(text.find("NOT FITTED"), std::string::npos) << text;
  const auto j = load(out / "flat.fit.json");
  EXPECT_FALSE(j["usable"].get<bool>());
  EXPECT_TRUE(j["parameters"].empty());
  EXPECT_FALSE(j["message"].get<std::string>().empty());
}

TEST(FitCli, PlotsAreWritten) {
  const fs::path out = fresh_dir("plots");
  ASSERT_EQ(run("fit " + kBench + "LBS-N01.csv " + kBench + "LBS-T10.csv --plots --out " + out.string(),
                out / "stdout.txt"), 0);
  for (const char* f : {"LBS-N01.png", "LBS-N01.stiffness.png", "LBS-T10.png"}) {
    ASSERT_TRUE(fs::exists(out / f)) << f;
    std::ifstream png(out / f, std::ios::binary);
    char magic[4] = {};
    png.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << f;
  }
}

// --store: each log's fit document lands in the HDF5 store under /fits/<sha256>/fit, the
// same JSON as <log>.fit.json; a second run over the same logs finds each document equal
// and writes nothing, so the store keeps its bytes exactly.
TEST(FitCli, StoreGetsEachFitDocumentAndRerunIsIdempotent) {
  const fs::path out = fresh_dir("store");
  const fs::path store_path = out / "fits.h5";
  const std::string args = "fit " + kBench + "LBS-N02.csv " + kBench + "LBS-T05.csv --out " + out.string() +
                           " --store " + store_path.string();
  auto documents = [&] {
    std::vector<nlohmann::json> docs;
    const auto store = graincal::store::Store::open(store_path);
    for (const char* n : {"LBS-N02", "LBS-T05"}) {
      const auto file_doc = load(out / (std::string(n) + ".fit.json"));
      const std::string sha = file_doc["provenance"]["sha256"];
      const auto doc = store.get_document("/fits/" + sha, "fit");
      EXPECT_TRUE(doc.has_value()) << n;
      if (!doc) continue;
      EXPECT_EQ(*doc, file_doc) << n;
      EXPECT_TRUE((*doc)["parameters"].contains(std::string(n) == "LBS-N02" ? "E_Pa" : "delta_slip_m")) << n;
      docs.push_back(*doc);
    }
    EXPECT_TRUE(store.list_logs().empty());  // fit stores results, not the logs (that is `import`)
    return docs;
  };
  ASSERT_EQ(run(args, out / "stdout.txt"), 0) << std::ifstream(out / "stdout.txt").rdbuf();
  ASSERT_TRUE(fs::exists(store_path));
  const auto first = documents();
  ASSERT_EQ(first.size(), 2u);
  auto bytes = [&] {
    std::ifstream in(store_path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string first_bytes = bytes();
  ASSERT_FALSE(first_bytes.empty());
  ASSERT_EQ(run(args, out / "stdout2.txt"), 0) << std::ifstream(out / "stdout2.txt").rdbuf();
  EXPECT_EQ(documents(), first) << "second run changed a stored fit";
  EXPECT_TRUE(bytes() == first_bytes) << "an identical rerun changed the store's bytes";
}
