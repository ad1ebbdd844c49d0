// The bank is plain HDF5: h5py (without skinbank) and h5dump read it as docs/bank-format.md says.
// Skipped when python3 with h5py, or h5dump, is not installed.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "store/bank.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

//! Runs a shell command; returns its exit status and stdout.
std::pair<int, std::string> run(const std::string& command) {
  std::string output;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return {-1, output};
  std::array<char, 4096> buf;
  while (std::size_t n = std::fread(buf.data(), 1, buf.size(), pipe)) output.append(buf.data(), n);
  return {::pclose(pipe), output};
}

std::uint64_t bits_sum(const float* v, std::size_t n) {
  std::uint64_t sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t bits;
    std::memcpy(&bits, v + i, 4);
    sum += bits;
  }
  return sum;
}

//! What read_bank_h5py.py prints for subject s (written in bank_format_test.cpp's bank).
std::string expected_summary(const SyntheticSubject& s, const TemplateRecord& t,
                             const std::string& subjects) {
  std::ostringstream out;
  out << "subjects=" << subjects << "\n";
  out << "vertex_count=" << s.info().vertex_count << " mapped_count=" << s.info().mapped_count
      << " triangle_count=" << s.info().triangle_count << " rows=" << s.tuples.size() << "," << s.faces.size()
      << "\n";
  out << "source_file=" << s.info().source_file << " note=µm ünïcödé\n";
  out << "rotation=";
  for (int i = 0; i < 9; ++i) out << (i ? "," : "") << s.info().to_scan.rotation[i] << ".0";
  out << "\n";
  std::uint64_t triangle_sum = 0, uvd_bits = 0;
  for (const SkinTuple& tuple : s.tuples) {
    if (tuple.mapped()) triangle_sum += tuple.triangle;
    const float uvd[3] = {tuple.u, tuple.v, tuple.d};
    uvd_bits += bits_sum(uvd, 3);
  }
  out << "triangle_sum=" << triangle_sum << "\nuvd_bits_sum=" << uvd_bits << "\n";
  std::uint64_t vertex_sum = 0;
  for (std::size_t i = 0; i < s.tuples.size(); ++i)
    if (!s.tuples[i].mapped()) vertex_sum += i;
  out << "unmapped=" << s.unmapped_positions.size() << " vertex_sum=" << vertex_sum << " position_bits_sum="
      << bits_sum(reinterpret_cast<const float*>(s.unmapped_positions.data()),
                  3 * s.unmapped_positions.size())
      << "\n";
  std::uint64_t faces_sum = 0;
  for (const Tri& f : s.faces) faces_sum += std::uint64_t(f[0]) + f[1] + f[2];
  out << "faces_sum=" << faces_sum << "\n";
  out << "base_vertices=" << s.header.base_vertices.size() << " template_vertices=" << t.mesh.vertices.size()
      << "\n";
  out << "landmarks=";
  for (std::size_t i = 0; i < t.landmark_names.size(); ++i) out << (i ? "," : "") << t.landmark_names[i];
  out << "\n";
  return out.str();
}

//! A python3 that has h5py (the first python3 on PATH may be a virtualenv without it), or "".
std::string python_with_h5py() {
  for (const char* python : {"python3", "/usr/bin/python3"})
    if (run(std::string(python) + " -c 'import h5py, numpy' 2>/dev/null").first == 0) return python;
  return {};
}

TEST(BankFormat, H5pyReadsTheBankWithoutSkinbank) {
  const std::string python = python_with_h5py();
  if (python.empty()) GTEST_SKIP() << "python3 with h5py not installed";
  const std::string script = python + " " SKINBANK_STORE_TEST_DIR "/read_bank_h5py.py ";
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto s = make_subject("igea", 150001, 200003, 21);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, make_subject("facefuns-f18", 1000, 2000, 22));
    add_subject(bank, s);
    // A writer in progress (its subject unlinked, in its metadata cache) while h5py reads.
    SubjectWriter pending = bank.begin_subject(make_subject("pending", 10, 10, 23).header, false);
    const auto [status, output] = run(script + "'" + path.string() + "' igea 2>&1");
    EXPECT_EQ(status, 0) << output;
    (void)pending;
  }
  const auto [status, output] = run(script + "'" + path.string() + "' igea 2>&1");
  ASSERT_EQ(status, 0) << output;
  EXPECT_EQ(output, expected_summary(s, small_template(), "facefuns-f18,igea"));
}

TEST(BankFormat, H5dumpShowsTheLayoutAndFilters) {
  if (run("command -v h5dump >/dev/null").first != 0) GTEST_SKIP() << "h5dump not installed";
  TempDir dir;
  const auto path = dir / "bank.h5";
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, make_subject("igea", 70000, 70000, 3));
  }
  const auto [status, output] = run("h5dump -H -p '" + path.string() + "' 2>&1");
  ASSERT_EQ(status, 0) << output;
  for (const char* expected :
       {"GROUP \"subjects\"", "GROUP \"igea\"", "DATASET \"uvd\"", "H5T_IEEE_F32LE", "PREPROCESSING SHUFFLE",
        "COMPRESSION DEFLATE { LEVEL 1 }", "CHECKSUM FLETCHER32", "ATTRIBUTE \"to_scan_rotation\"",
        "( 70000, 3 ) / ( H5S_UNLIMITED, 3 )", "CHUNKED ( 16384, 3 )"})
    EXPECT_NE(output.find(expected), std::string::npos) << "h5dump -H -p lacks " << expected;
  const auto [format_status, format] = run("h5dump -a /format '" + path.string() + "' 2>&1");
  EXPECT_EQ(format_status, 0);
  EXPECT_NE(format.find("\"skinbank-bank\""), std::string::npos) << format;
}

}  // namespace
}  // namespace skinbank::store
