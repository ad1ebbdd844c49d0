// The command line against hostile and mistaken input: outputs that name an input, non-regular
// inputs, absurd coordinates and landmarks, banks edited or damaged behind valid checksums, deep
// JSON, a full disk, an interrupted write, and the error contract (one line "skinbank <command>:
// <file>: <problem>", exit 1 for bad input, 2 for usage). Every case must end in a clean error,
// never a crash, a hang or a lost file.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <thread>

#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

using testing::file_bytes;
void put_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

//! A shell command line (for ulimit, timeout), stdout and stderr together.
Outcome shell(const std::string& command) {
  Outcome r;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, n);
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

//! skinbank under `timeout`: a hang shows as exit code 124 instead of a stuck test.
Outcome run_bounded(const std::string& args, int seconds = 60) {
  return shell("timeout -s KILL " + std::to_string(seconds) + " " + std::string(SKINBANK_EXE) + " " + args);
}

std::size_t lines(const std::string& s) { return std::size_t(std::count(s.begin(), s.end(), '\n')); }

//! The error contract: exit code, one line, starting "skinbank <command>: ", containing `what`.
void expect_error(const Outcome& r, int code, const std::string& command, const std::string& what) {
  EXPECT_EQ(r.code, code) << r.out;
  EXPECT_EQ(lines(r.out), 1u) << r.out;
  EXPECT_EQ(r.out.rfind("skinbank " + command + ": ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find(what), std::string::npos) << "expected '" << what << "' in: " << r.out;
}

//! f26 with vertex `index` moved to x = `x` (binary little-endian PLY of float x, y, z).
std::filesystem::path f26_with_vertex_at(const std::filesystem::path& dir, std::uint64_t index, float x) {
  std::string bytes = file_bytes(testing::data_path("facefuns/f26.ply"));
  const std::size_t body = bytes.find("end_header\n") + 11;
  std::memcpy(bytes.data() + body + 12 * index, &x, 4);
  char name[64];
  std::snprintf(name, sizeof name, "f26_x%g.ply", double(x));
  const std::filesystem::path out = dir / name;
  put_bytes(out, bytes);
  return out;
}

//! One f26 bank for the whole suite (adding takes a second or two); tests work on copies.
class HostileInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared_ = new testing::TempDir;
    ASSERT_TRUE(
        testing::shared_fixture("bank-f26-landmarks", shared_->path(), [](const std::filesystem::path& into) {
          return testing::add_scans(
              into / "bank.h5",
              {{"facefuns/f26.ply", "f26 --landmarks-out " + q(into / "f26_landmarks.csv")}});
        }));
  }
  static void TearDownTestSuite() {
    delete shared_;
    shared_ = nullptr;
  }
  void SetUp() override {
    std::filesystem::copy_file(*shared_ / "bank.h5", bank_);
    original_ = file_bytes(bank_);
  }
  //! The bank still holds exactly what it held.
  void expect_bank_intact() const { EXPECT_TRUE(file_bytes(bank_) == original_) << bank_ << " changed"; }
  static std::filesystem::path landmarks() { return *shared_ / "f26_landmarks.csv"; }

  //! Rewrites attribute `name` of /subjects/f26 (same type) through HDF5, so every checksum HDF5
  //! keeps stays valid. The summary goes (readers would take it instead), as in a bank written
  //! before it existed.
  void write_attribute(const char* name, hid_t type, const void* value) const {
    hid_t file = H5Fopen(bank_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    hid_t g = H5Gopen2(file, "/subjects/f26", H5P_DEFAULT);
    H5Adelete(g, "summary");
    hid_t attr = H5Aopen(g, name, H5P_DEFAULT);
    ASSERT_GE(attr, 0) << name;
    EXPECT_GE(H5Awrite(attr, type, value), 0);
    H5Aclose(attr);
    H5Gclose(g);
    H5Fclose(file);
  }
  //! Replaces a string attribute of /subjects/f26 by `value` (a fixed-length string); the summary
  //! goes, as in write_attribute.
  void write_string_attribute(const char* name, const std::string& value) const {
    hid_t file = H5Fopen(bank_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t g = H5Gopen2(file, "/subjects/f26", H5P_DEFAULT);
    H5Adelete(g, "summary");
    H5Adelete(g, name);
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, value.size());
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t attr = H5Acreate2(g, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    EXPECT_GE(H5Awrite(attr, type, value.data()), 0);
    H5Aclose(attr);
    H5Sclose(space);
    H5Tclose(type);
    H5Gclose(g);
    H5Fclose(file);
  }

  static testing::TempDir* shared_;
  testing::TempDir dir_;
  std::filesystem::path bank_ = dir_ / "bank.h5";
  std::string original_;
  const std::filesystem::path f26_ = testing::data_path("facefuns/f26.ply");
  const std::filesystem::path f36_ = testing::data_path("facefuns/f36.ply");
};
testing::TempDir* HostileInput::shared_ = nullptr;

// --- no output overwrites an input --------------------------------------------------------------

TEST_F(HostileInput, EveryOutputOptionThatNamesTheBankIsRefusedBeforeWork) {
  expect_error(run("add " + q(bank_) + " " + q(f36_) + " --landmarks-out " + q(bank_)), 1, "add",
               "--landmarks-out names the bank");
  expect_error(run("regions " + q(bank_) + " -o " + q(bank_)), 1, "regions", "--output names the bank");
  expect_error(run("center " + q(bank_) + " -o " + q(bank_)), 1, "center", "");
  expect_error(run("augment " + q(bank_) + " " + q(f36_) + " --skin f26 -o " + q(dir_ / "a.ply") +
                   " --landmarks-out " + q(bank_)),
               1, "augment", "--landmarks-out names the bank");
  expect_error(run("render " + q(bank_) + " --subject f26 -o " + q(bank_)), 1, "render", "");
  expect_bank_intact();
  EXPECT_FALSE(std::filesystem::exists(dir_ / "a.ply"));
}

TEST_F(HostileInput, AnOutputThatIsTheBankUnderAnotherNameIsRefused) {
  // A bank named like a mesh, reached by its own name, a symbolic link and a hard link.
  const std::filesystem::path ply = dir_ / "bank.ply";
  std::filesystem::rename(bank_, ply);
  std::filesystem::create_symlink(ply, dir_ / "link.ply");
  std::filesystem::create_hard_link(ply, dir_ / "hard.ply");
  for (const char* out : {"bank.ply", "link.ply", "hard.ply", "sub/../bank.ply"})
    expect_error(run("reconstitute " + q(ply) + " --skin f26 -o " + q(dir_ / out)), 1, "reconstitute",
                 "names the bank");
  expect_error(run("print " + q(ply) + " --skin f26 --height 60mm -o " + q(dir_ / "hard.ply")), 1, "print",
               "names the input");
  EXPECT_TRUE(file_bytes(ply) == original_);
}

TEST_F(HostileInput, FitAndAddNeverWriteOverTheScanOrItsLandmarks) {
  const std::filesystem::path scan = dir_ / "scan.ply";
  std::filesystem::copy_file(f36_, scan);
  const std::string scan_bytes = file_bytes(scan);
  expect_error(run("fit " + q(scan) + " -o " + q(scan)), 1, "fit", "-o names the scan");
  expect_error(run("fit " + q(scan) + " -o " + q(dir_ / "base.ply") + " --landmarks-out " + q(scan)), 1,
               "fit", "--landmarks-out names the scan");
  expect_error(run("add " + q(dir_ / "new.h5") + " " + q(scan) + " --landmarks " + q(landmarks()) +
                   " --landmarks-out " + q(landmarks())),
               1, "add", "--landmarks-out names the landmark file");
  expect_error(run("add " + q(scan) + " " + q(scan)), 1, "add", "names the scan");
  EXPECT_TRUE(file_bytes(scan) == scan_bytes);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "new.h5"));
}

TEST_F(HostileInput, ManifestOutputsOutsideTheOutputFolderFailTheirRow) {
  const std::filesystem::path out = dir_ / "deep" / "out";
  std::filesystem::create_directories(out);
  const std::filesystem::path manifest = dir_ / "jobs.csv";
  const std::string scan = f36_.string();
  put_bytes(manifest, "input,output\n" + scan + ",../../bank.h5\n" + scan + ",../../x.ply\n" + scan + "," +
                          (dir_ / "abs.ply").string() + "\n" + scan + ",sub/../../y.ply\n");
  const Outcome r = run("augment " + q(bank_) + " --manifest " + q(manifest) + " --skin f26 -o " + q(out));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("0 of 4 rows done, 4 failed"), std::string::npos) << r.out;
  for (const char* line : {"line 2", "line 3", "line 4", "line 5"})
    EXPECT_NE(r.out.find(std::string("jobs.csv ") + line + ": "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("resolves outside the output folder"), std::string::npos) << r.out;
  for (const char* name : {"x.ply", "abs.ply", "y.ply", "deep/y.ply"})
    EXPECT_FALSE(std::filesystem::exists(dir_ / name));
  expect_bank_intact();
}

TEST_F(HostileInput, ASymlinkedLockFileIsNotWrittenThrough) {
  const std::filesystem::path victim = dir_ / "victim.txt";
  put_bytes(victim, "precious\n");
  std::filesystem::create_symlink(victim, bank_.string() + ".lock");
  expect_error(run("add " + q(bank_) + " " + q(f36_)), 1, "add", "is a symbolic link");
  EXPECT_EQ(file_bytes(victim), "precious\n");
  std::filesystem::remove(bank_.string() + ".lock");
  std::filesystem::create_hard_link(victim, bank_.string() + ".lock");
  expect_error(run("add " + q(bank_) + " " + q(f36_)), 1, "add", "not a plain file of its own");
  EXPECT_EQ(file_bytes(victim), "precious\n");
  expect_bank_intact();
}

// --- no hang ------------------------------------------------------------------------------------

TEST_F(HostileInput, NonRegularInputsAreRefusedAtOnce) {
  const std::filesystem::path fifo = dir_ / "fifo.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::filesystem::create_directory(dir_ / "dir.ply");
  const auto start = std::chrono::steady_clock::now();
  expect_error(run_bounded("add " + q(dir_ / "b.h5") + " /dev/zero"), 1, "add",
               "/dev/zero: not a regular file");
  expect_error(run_bounded("add " + q(dir_ / "b.h5") + " " + q(fifo)), 1, "add",
               "not a regular file (a FIFO)");
  expect_error(run_bounded("add " + q(dir_ / "b.h5") + " " + q(dir_ / "dir.ply")), 1, "add",
               "not a regular file (a directory)");
  expect_error(run_bounded("verify " + q(fifo)), 1, "verify", "a FIFO");
  expect_error(run_bounded("fit " + q(fifo) + " -o " + q(dir_ / "f.ply")), 1, "fit", "a FIFO");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(20));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "b.h5"));
}

TEST_F(HostileInput, FacesDeclaredButNotStoredAreRefusedBeforeReading) {
  // faces replaced by a (2^40, 3) chunked dataset with no chunk stored, triangle_count to match.
  const std::uint64_t huge = std::uint64_t(1) << 40;
  {
    hid_t file = H5Fopen(bank_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    H5Ldelete(file, "/subjects/f26/faces", H5P_DEFAULT);
    const hsize_t dims[2] = {huge, 3}, chunk[2] = {16384, 3};
    hid_t space = H5Screate_simple(2, dims, nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    hid_t ds = H5Dcreate2(file, "/subjects/f26/faces", H5T_STD_U32LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    ASSERT_GE(ds, 0);
    H5Dclose(ds);
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Fclose(file);
  }
  write_attribute("triangle_count", H5T_NATIVE_UINT64, &huge);
  const auto start = std::chrono::steady_clock::now();
  expect_error(run_bounded("reconstitute " + q(bank_) + " --skin f26 -o " + q(dir_ / "r.ply"), 30), 1,
               "reconstitute", "are stored (damaged bank)");
  expect_error(run_bounded("print " + q(bank_) + " --skin f26 --height 60mm -o " + q(dir_ / "p.stl"), 30), 1,
               "print", "are stored (damaged bank)");
  EXPECT_EQ(run_bounded("verify " + q(bank_), 30).code, 1);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(30));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "r.ply"));
}

// --- values as well as formats ------------------------------------------------------------------

TEST_F(HostileInput, AnAbsurdCoordinateIsAnErrorNamingTheVertexBeforeAnyScene) {
  for (const float x : {3e38f, 1e30f, 1e20f, 1e10f}) {
    const std::filesystem::path scan = f26_with_vertex_at(dir_.path(), 100, x);
    const auto start = std::chrono::steady_clock::now();
    // An id of its own: the scan's name holds a '+', which no id may (refused before any reading).
    expect_error(run_bounded("add " + q(dir_ / "b.h5") + " " + q(scan) + " --id absurd"), 1, "add",
                 scan.string() + ": vertex 100 at (");
    expect_error(run_bounded("fit " + q(scan) + " -o " + q(dir_ / "base.ply")), 1, "fit", "vertex 100 at (");
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(20)) << x;
    const Outcome render = run_bounded("render " + q(scan) + " -o " + q(dir_ / "r.png"));
    if (x >= 1e20f)
      expect_error(render, 1, "render", scan.string() + ": vertex 100 has a coordinate beyond 1e18");
    else
      EXPECT_EQ(render.code, 0) << render.out;  // a viewer draws what it is given, without aborting
  }
  EXPECT_FALSE(std::filesystem::exists(dir_ / "b.h5"));
  // An ordinary scan still passes the check.
  EXPECT_EQ(run("fit " + q(f26_) + " -o " + q(dir_ / "base.ply")).code, 0);
}

TEST_F(HostileInput, LandmarksFarFromTheMeshAreRefused) {
  std::string csv = file_bytes(landmarks());
  const std::size_t first_comma = csv.find(',');
  const std::string name = csv.substr(0, first_comma);
  const std::string far = name + ",1e6,0,0" + csv.substr(csv.find('\n'));
  put_bytes(dir_ / "far.csv", far);
  expect_error(run("add " + q(dir_ / "b.h5") + " " + q(f26_) + " --landmarks " + q(dir_ / "far.csv")), 1,
               "add", "landmark '" + name + "' at (1e+06, 0, 0) is far from the mesh");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "b.h5"));
  put_bytes(dir_ / "nose.csv", "nose_tip,1e20,0,0\n");
  expect_error(
      run_bounded("render " + q(f26_) + " --landmarks " + q(dir_ / "nose.csv") + " -o " + q(dir_ / "l.png")),
      1, "render", "landmark 'nose_tip' at (1e+20, 0, 0) is far from the mesh");
  // The landmarks as written, with a byte order mark and quoted names, are accepted.
  std::string quoted = "\xEF\xBB\xBF";
  for (std::size_t at = 0; at < csv.size();) {
    const std::size_t comma = csv.find(',', at), end = csv.find('\n', at);
    quoted += "\"" + csv.substr(at, comma - at) + "\"" + csv.substr(comma, end - comma) + "\r\n";
    at = end + 1;
  }
  put_bytes(dir_ / "quoted.csv", quoted);
  const Outcome ok =
      run("fit " + q(f26_) + " --landmarks " + q(dir_ / "quoted.csv") + " -o " + q(dir_ / "base.ply"));
  EXPECT_EQ(ok.code, 0) << ok.out;
}

TEST_F(HostileInput, AnOffsetBeyondMaxOffsetIsFoundByVerifyAndRefusedByReaders) {
  // skin/uvd[first mapped row, 2] = 1e38, written through HDF5 (valid Fletcher32).
  hid_t file = H5Fopen(bank_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t tri = H5Dopen2(file, "/subjects/f26/skin/triangle", H5P_DEFAULT);
  std::vector<std::uint32_t> t(30204);
  H5Dread(tri, H5T_NATIVE_UINT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, t.data());
  H5Dclose(tri);
  const hsize_t row =
      hsize_t(std::find_if(t.begin(), t.end(), [](std::uint32_t v) { return v != 0xffffffffu; }) - t.begin());
  hid_t ds = H5Dopen2(file, "/subjects/f26/skin/uvd", H5P_DEFAULT);
  hid_t fs = H5Dget_space(ds);
  const hsize_t start[2] = {row, 2}, count[2] = {1, 1};
  H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr);
  hid_t ms = H5Screate_simple(2, count, nullptr);
  const float big = 1e38f;
  ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_FLOAT, ms, fs, H5P_DEFAULT, &big), 0);
  H5Sclose(ms);
  H5Sclose(fs);
  H5Dclose(ds);
  H5Fclose(file);

  const Outcome v = run("verify " + q(bank_));
  EXPECT_EQ(v.code, 1) << v.out;
  EXPECT_NE(v.out.find("/subjects/f26/skin/uvd: row " + std::to_string(row) + ": offset d = "),
            std::string::npos)
      << v.out;
  expect_error(run("reconstitute " + q(bank_) + " --skin f26 -o " + q(dir_ / "r.ply")), 1, "reconstitute",
               "beyond the max_offset");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "r.ply"));
  expect_error(run_bounded("render " + q(bank_) + " --subject f26 --what scan -o " + q(dir_ / "r.png")), 1,
               "render", "beyond the max_offset");
}

TEST_F(HostileInput, EditedAttributesFailVerify) {
  const double zero = 0, nan = std::nan("");
  struct Edit {
    std::string what;
    std::function<void()> apply;
    std::string problem;
  };
  const std::vector<Edit> edits = {
      {"scale 0", [&] { write_attribute("to_scan_scale", H5T_NATIVE_DOUBLE, &zero); }, "to_scan_scale is 0"},
      {"scale NaN", [&] { write_attribute("to_scan_scale", H5T_NATIVE_DOUBLE, &nan); },
       "not a finite positive"},
      {"rotation NaN",
       [&] {
         const double r[9] = {nan, 0, 0, 0, 1, 0, 0, 0, 1};
         write_attribute("to_scan_rotation", H5T_NATIVE_DOUBLE, r);
       },
       "to_scan_rotation is not an orthonormal"},
      {"source hash", [&] { write_string_attribute("source_hash", "xxh3-64:0000000000000000"); },
       "do not match their checksum"},
      {"parameters", [&] { write_string_attribute("parameters", "{\"max_offset\":0.5}"); },
       "do not match their checksum"},
  };
  for (const Edit& e : edits) {
    std::filesystem::remove(bank_);
    put_bytes(bank_, original_);
    e.apply();
    const Outcome r = run("verify " + q(bank_));
    EXPECT_EQ(r.code, 1) << e.what << ": " << r.out;
    EXPECT_NE(r.out.find(e.problem), std::string::npos) << e.what << ": " << r.out;
  }
}

TEST_F(HostileInput, DeeplyNestedParametersNeitherCrashNorFloodInfo) {
  for (const std::size_t depth : {std::size_t(30000), std::size_t(100000)}) {
    write_string_attribute("parameters", std::string(depth, '[') + std::string(depth, ']'));
    const auto start = std::chrono::steady_clock::now();
    for (const char* json : {"", " --json"}) {
      const Outcome r = run_bounded("info " + q(bank_) + " f26" + json, 30);
      EXPECT_EQ(r.code, 0) << r.out.substr(0, 500);
      EXPECT_LT(r.out.size(), 100000u);
      EXPECT_NE(r.out.find("nested deeper than 64 levels"), std::string::npos) << r.out.substr(0, 500);
    }
    const Outcome v = run_bounded("verify " + q(bank_), 30);
    EXPECT_EQ(v.code, 1) << v.out.substr(0, 500);
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(20));
  }
}

// --- the error contract -------------------------------------------------------------------------

TEST_F(HostileInput, UsageErrorsExitTwoAndBadInputOneOnOneLine) {
  expect_error(run("list " + q(dir_ / "nothere.h5")), 1, "list", "nothere.h5: no such file");
  expect_error(run("list " + q(bank_) + " --bogus"), 2, "list", "--bogus");
  expect_error(run("list"), 2, "list", "bank is required");
  expect_error(run("add " + q(bank_) + " " + q(dir_.path())), 1, "add", "not a regular file (a directory)");
  expect_error(run("reconstitute " + q(bank_) + " --skin f26 --weights nose=2 -o " + q(dir_ / "w.ply")), 2,
               "reconstitute", "--weights: applies only with --exaggerate");
  expect_error(run("reconstitute " + q(bank_) + " --skin f26 --center f26 -o " + q(dir_ / "w.ply")), 2,
               "reconstitute", "--center: applies only with --exaggerate");
  expect_error(
      run("augment " + q(bank_) + " " + q(f36_) + " --skin f26 --weights nose=2 -o " + q(dir_ / "w.ply")), 2,
      "augment", "--weights: applies only with --exaggerate");
  expect_error(run("render " + q(bank_) + " --subject f26 -o " + q(dir_ / "out.jpg")), 1, "render",
               "written as PNG only");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "out.jpg"));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "w.ply"));
  EXPECT_EQ(run("--help").code, 0);
  EXPECT_EQ(run("add --help").code, 0);
}

TEST_F(HostileInput, BinaryAndHugeTextInMessagesIsEscapedAndCut) {
  const Outcome binary = run("list " + q(dir_ / "bad\x01\x1b[31mname\xff.h5"));
  expect_error(binary, 1, "list", "bad\\x01\\x1b[31mname\\xff.h5: no such file");
  const std::string huge(100000, 'n');  // one argument may hold at most 128 KiB
  const Outcome cut = run("add " + q(bank_) + " " + q(f36_) + " --id " + huge);
  EXPECT_EQ(cut.code, 2);  // an id that is not one is a bad value of --id: a usage error
  EXPECT_EQ(lines(cut.out), 1u);
  EXPECT_LT(cut.out.size(), 1200u) << cut.out.size();
  EXPECT_NE(cut.out.find("bytes cut"), std::string::npos) << cut.out;
  const Outcome v = run("verify " + q(bank_));  // opened for writing, so compared by content
  EXPECT_EQ(v.code, 0) << v.out;
  EXPECT_NE(v.out.find(": ok: 1 subjects"), std::string::npos) << v.out;
}

TEST_F(HostileInput, AZeroByteFileBecomesANewBank) {
  const std::filesystem::path empty = dir_ / "tmp.XXXXXX";
  put_bytes(empty, "");
  const Outcome r = run("add " + q(empty) + " " + q(f36_));
  ASSERT_EQ(r.code, 0) << r.out;
  const Outcome l = run("list " + q(empty));
  EXPECT_NE(l.out.find("f36"), std::string::npos) << l.out;
  EXPECT_EQ(run("add " + q(empty) + " " + q(f26_)).code, 0);
}

TEST_F(HostileInput, AFileSizeLimitIsAnErrorAndTheBankGivesBackItsSpace) {
  const std::uintmax_t before = std::filesystem::file_size(bank_);
  // /bin/sh's ulimit -f counts 512-byte blocks: room for the bank, not for a second subject.
  const std::uintmax_t limit_blocks = before / 512 + 400;
  const Outcome add = shell("ulimit -f " + std::to_string(limit_blocks) + "; exec " + SKINBANK_EXE + " add " +
                            q(bank_) + " " + q(f36_));
  expect_error(add, 1, "add", "File too large");
  EXPECT_EQ(std::filesystem::file_size(bank_), before);
  const Outcome v = run("verify " + q(bank_));
  EXPECT_EQ(v.code, 0) << v.out;
  const Outcome fresh = shell("ulimit -f 200; exec " + std::string(SKINBANK_EXE) + " add " +
                              q(dir_ / "new.h5") + " " + q(f36_));
  expect_error(fresh, 1, "add", "File too large");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "new.h5"));
  const Outcome out = shell("ulimit -f 200; exec " + std::string(SKINBANK_EXE) + " reconstitute " + q(bank_) +
                            " --skin f26 -o " + q(dir_ / "r.ply"));
  expect_error(out, 1, "reconstitute", "File too large");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "r.ply.partial"));
}

TEST_F(HostileInput, SigtermAndSigintRemoveThePartialOutput) {
  // igea reconstitutes for a few hundred milliseconds: long enough to be interrupted mid-write.
  const std::filesystem::path igea_bank = dir_ / "igea.h5";
  ASSERT_EQ(run("add " + q(igea_bank) + " " + q(testing::data_path("igea.ply"))).code, 0);
  for (const int sig : {SIGTERM, SIGINT}) {
    const std::filesystem::path out = dir_ / "igea.ply", partial = dir_ / "igea.ply.partial";
    const pid_t pid = fork();
    if (pid == 0) {
      ::execl(SKINBANK_EXE, SKINBANK_EXE, "reconstitute", igea_bank.c_str(), "--skin", "igea", "-o",
              out.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    bool seen = false;
    for (int i = 0; i < 20000 && !seen; ++i) {
      seen = std::filesystem::exists(partial);
      if (!seen) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    ASSERT_TRUE(seen) << "the partial file never appeared";
    ::kill(pid, sig);
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (WIFSIGNALED(status)) {
      EXPECT_EQ(WTERMSIG(status), sig);
      EXPECT_FALSE(std::filesystem::exists(partial)) << "signal " << sig;
      EXPECT_FALSE(std::filesystem::exists(out));
    }  // else it finished first: nothing to check this round
    std::filesystem::remove(out);
  }
}

TEST_F(HostileInput, AnInterruptedFirstAddLeavesNoFiles) {
  // The bank appears when the fit has passed, before the mapping (about a second on igea); the
  // interrupt comes while the first subject is being written.
  for (const int sig : {SIGINT, SIGTERM}) {
    const std::filesystem::path dir = dir_ / ("interrupted-" + std::to_string(sig));
    std::filesystem::create_directories(dir);
    const std::filesystem::path bank = dir / "new.h5";
    const std::string scan = testing::data_path("igea.ply").string();
    const pid_t pid = fork();
    if (pid == 0) {
      ::execl(SKINBANK_EXE, SKINBANK_EXE, "add", bank.c_str(), scan.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    bool seen = false;
    for (int i = 0; i < 300000 && !seen; ++i) {
      seen = std::filesystem::exists(bank);
      if (!seen) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    ASSERT_TRUE(seen) << "the bank never appeared";
    ::kill(pid, sig);
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (!WIFSIGNALED(status)) continue;  // it finished first: nothing to check this round
    EXPECT_EQ(WTERMSIG(status), sig);
    std::vector<std::string> left;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      left.push_back(e.path().filename().string());
    EXPECT_TRUE(left.empty()) << "signal " << sig << " left " << left.size() << " files, the first "
                              << (left.empty() ? "" : left.front());
  }
}

TEST_F(HostileInput, ProgressLinesAreClearedAndVerifyNamesTheSubject) {
  // Under a pseudo-terminal (script), where the progress line is drawn.
  const std::filesystem::path typescript = dir_ / "typescript";
  const Outcome add =
      shell("script -qec " + q(std::string(SKINBANK_EXE) + " add " + bank_.string() + " " + f36_.string()) +
            " " + q(typescript));
  ASSERT_EQ(add.code, 0) << add.out;
  const std::string text = file_bytes(typescript);
  const std::size_t summary = text.find("added 'f36'");
  ASSERT_NE(summary, std::string::npos) << text;
  // Whatever the terminal showed last before the summary was a cleared line or a line break.
  const std::string before = text.substr(0, summary);
  EXPECT_TRUE(before.ends_with("\r\033[K") || before.ends_with("\n"))
      << before.substr(before.size() > 80 ? before.size() - 80 : 0);
  const Outcome verify = shell("script -qec " + q(std::string(SKINBANK_EXE) + " verify " + bank_.string()) +
                               " " + q(typescript));
  ASSERT_EQ(verify.code, 0) << verify.out;
  EXPECT_NE(file_bytes(typescript).find("subject 'f36'"), std::string::npos);
}

}  // namespace
}  // namespace skinbank
