// End to end: a command whose output cannot be written fails, names the file and the OS's
// reason, and leaves no empty or partial file (data_formats/text/atomic_write.hpp, used by
// fit, diagnose, params, ranges, gmax, export and the gnuplot helper).
// How a write is made to fail while the tests run as root (permissions do not stop root):
//  - an output path that is a link to /dev/full: every write(2) there fails with ENOSPC;
//  - an --out folder on /proc, where no file can be created;
//  - a real full disk: a 64 KiB tmpfs, filled, in a private mount namespace (`unshare -rm`);
//    skipped, saying why, where namespaces are not allowed.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "tests/test_data.hpp"
#include "tests/tools/run_command.hpp"

namespace fs = std::filesystem;
using graincal::testing::run_shell;

namespace {

const std::string kBench = graincal::test::bench_data_dir().string() + "/";

// With a time limit: a program that reads back what went to /dev/full reads zeros forever
// (gnuplot did, on its script, before outputs were checked), and a test must fail, not hang.
graincal::testing::CommandResult run_graincal(const std::string& args) {
  return run_shell("timeout 120 '" + std::string(GRAINCAL_EXE) + "' " + args);
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("graincal_test_cli_outputs_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A folder whose `name` is a link to /dev/full: writing that output fails with ENOSPC.
fs::path folder_with_full_file(const std::string& test, const std::string& name) {
  const fs::path d = fresh_dir(test);
  fs::create_symlink("/dev/full", d / name);
  return d;
}

// fit.json of a normal and a tangential bench log, and the parameter file made from them.
const fs::path& fitted() {
  static const fs::path d = [] {
    const fs::path dir = fresh_dir("fitted");
    const auto f = run_graincal("fit " + kBench + "LBS-N01.csv " + kBench + "LBS-T05.csv --out " + dir.string());
    EXPECT_EQ(f.exit_code, 0) << f.output;
    const auto p = run_graincal("params " + (dir / "LBS-N01.fit.json").string() + " " +
                                (dir / "LBS-T05.fit.json").string() + " --out " + (dir / "P.toml").string());
    EXPECT_EQ(p.exit_code, 0) << p.output;
    return dir;
  }();
  return d;
}

std::string fit_results() {
  return (fitted() / "LBS-N01.fit.json").string() + " " + (fitted() / "LBS-T05.fit.json").string();
}

void expect_failure_naming(const graincal::testing::CommandResult& r, const std::string& file,
                           const std::string& reason = "No space left on device") {
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(file), std::string::npos) << "the message should name " << file << ":\n" << r.output;
  EXPECT_NE(r.output.find(reason), std::string::npos) << "the message should say " << reason << ":\n" << r.output;
}

}  // namespace

TEST(CliOutputs, FitWhoseJsonCannotBeWrittenFailsNamingTheFileAndTheReason) {
  const fs::path out = folder_with_full_file("fit_full", "LBS-N01.fit.json");
  expect_failure_naming(run_graincal("fit " + kBench + "LBS-N01.csv --out " + out.string()),
                        (out / "LBS-N01.fit.json").string());
}

TEST(CliOutputs, FitIntoAFolderWhereNoFileCanBeCreatedFails) {
  if (!fs::is_directory("/proc/self")) GTEST_SKIP() << "no /proc here";
  const auto r = run_graincal("fit " + kBench + "LBS-N01.csv --out /proc/self");
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("/proc/self/LBS-N01.fit.json"), std::string::npos) << r.output;
}

TEST(CliOutputs, FitWhosePlotScriptCannotBeWrittenFails) {
  const fs::path out = folder_with_full_file("plot_full", "LBS-N01.png.gp");
  expect_failure_naming(run_graincal("fit " + kBench + "LBS-N01.csv --plots --out " + out.string()),
                        (out / "LBS-N01.png.gp").string());
  EXPECT_FALSE(fs::exists(out / "LBS-N01.png")) << "no image without its script";
}

TEST(CliOutputs, DiagnoseWhoseJsonCannotBeWrittenFailsNamingTheFileAndTheReason) {
  const fs::path out = folder_with_full_file("diagnose_full", "LBS-N01.diagnosis.json");
  expect_failure_naming(run_graincal("diagnose " + kBench + "LBS-N01.csv --no-plot --out " + out.string()),
                        (out / "LBS-N01.diagnosis.json").string());
}

TEST(CliOutputs, ParamsThatCannotWriteItsFileFails) {
  expect_failure_naming(run_graincal("params " + fit_results() + " --out /dev/full"), "/dev/full");
}

TEST(CliOutputs, RangesThatCannotWriteItsFileFails) {
  expect_failure_naming(run_graincal("ranges " + fitted().string() + " --out /dev/full"), "/dev/full");
}

TEST(CliOutputs, ExportWhoseDeckCannotBeWrittenFails) {
  const fs::path out = folder_with_full_file("export_full", "in.graincal");
  expect_failure_naming(run_graincal("export " + (fitted() / "P.toml").string() +
                                     " --engine lammps --probe two-sphere --out " + out.string()),
                        (out / "in.graincal").string());
}

// A failed gmax made its --out folder: the folder goes again, as it holds nothing.
TEST(CliOutputs, GmaxThatFailsLeavesNoEmptyOutputFolder) {
  const fs::path d = fresh_dir("gmax_fails");
  std::ofstream(d / "bad.toml") << "this is not a parameter file\n";
  const auto r = run_graincal("gmax --params " + (d / "bad.toml").string() + " --pressures 100,200 --out " +
                              (d / "series/new").string());
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(d / "series")) << r.output;
  std::ofstream(d / "bad.h5") << "not HDF5\n";
  const auto s = run_graincal("gmax " + (d / "bad.h5").string() + " --out " + (d / "states").string());
  EXPECT_NE(s.exit_code, 0) << s.output;
  EXPECT_FALSE(fs::exists(d / "states")) << s.output;
}

// The disk of the report: fit, diagnose, params and ranges on a file system with no space
// left. Each fails, says so, and leaves no empty file and no temporary behind.
TEST(CliOutputs, OnAFullDiskEveryCommandFailsAndLeavesNoEmptyFile) {
  if (run_shell("unshare -rm true").exit_code != 0)
    GTEST_SKIP() << "unshare -rm is not allowed here: no private mount namespace for a small full tmpfs";
  const fs::path d = fresh_dir("full_disk"), disk = d / "disk", in = fitted();
  fs::create_directories(disk);
  const std::string exe = std::string("'") + GRAINCAL_EXE + "'";
  const std::string script =
      "mount -t tmpfs -o size=64k tmpfs " + disk.string() + " || exit 77\n" +
      "mkdir " + (disk / "fit").string() + " " + (disk / "diag").string() + "\n" +
      "dd if=/dev/zero of=" + (disk / "fill").string() + " bs=4k 2>/dev/null\n" +
      exe + " fit " + kBench + "LBS-N01.csv --plots --out " + (disk / "fit").string() + " > " +
      (d / "fit.txt").string() + " 2>&1; echo fit=$?\n" +
      exe + " diagnose " + kBench + "LBS-N01.csv --out " + (disk / "diag").string() + " > " +
      (d / "diagnose.txt").string() + " 2>&1; echo diagnose=$?\n" +
      exe + " params " + fit_results() + " --out " + (disk / "P.toml").string() +
      " > /dev/null 2>&1; echo params=$?\n" +
      exe + " ranges " + in.string() + " --out " + (disk / "ranges.json").string() +
      " > /dev/null 2>&1; echo ranges=$?\n" +
      "echo left:; find " + disk.string() + " -type f ! -name fill \\( -size 0 -o -name '*.tmp.*' \\)\n";
  std::ofstream(d / "full.sh") << script;
  const auto r = run_shell("unshare -rm sh " + (d / "full.sh").string());
  if (r.exit_code == 77) GTEST_SKIP() << "no tmpfs mount in the namespace: " << r.output;
  for (const char* command : {"fit", "diagnose", "params", "ranges"})
    EXPECT_NE(r.output.find(std::string(command) + "=1"), std::string::npos) << command << " should fail:\n" << r.output;
  const std::string left = r.output.substr(r.output.find("left:") + 5);
  EXPECT_EQ(left.find_first_not_of(" \n"), std::string::npos) << "empty or temporary files left:" << left;
  std::ifstream fit_text(d / "fit.txt");
  const std::string fit_output((std::istreambuf_iterator<char>(fit_text)), {});
  EXPECT_NE(fit_output.find((disk / "fit/LBS-N01.fit.json").string()), std::string::npos) << fit_output;
  EXPECT_NE(fit_output.find("No space left on device"), std::string::npos) << fit_output;
}
