#pragma once
// The 13 shared scans (igea and the 12 facefuns faces) as a build manifest, their bank built by two
// `skinbank build --shard K/2` runs merged into an index (a shared fixture: the serial reference of the
// sharded tests), and the check that a subject reconstitutes to the same bytes from two banks.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank::testing {

//! In manifest order; build hands them out largest first: igea, then the faces (all of one size) in
//! this order.
inline const std::vector<std::string> kThirteen = {"igea", "f18", "f26", "f36", "f46", "f56", "f66",
                                                   "m18",  "m26", "m36", "m46", "m56", "m66"};

//! A build manifest of the shared scans `ids` (of kThirteen), in that order.
inline std::filesystem::path write_manifest(const std::filesystem::path& path,
                                            const std::vector<std::string>& ids) {
  std::ofstream out(path);
  out << "id,scan\n";
  for (const std::string& id : ids)
    out << id << "," << data_path(id == "igea" ? "igea.ply" : "facefuns/" + id + ".ply").string() << "\n";
  return path;
}

inline std::filesystem::path write_thirteen_manifest(const std::filesystem::path& path) {
  return write_manifest(path, kThirteen);
}

//! The fixture's folder: scans.csv, shard-0.h5 and shard-1.h5 (build --shard 0/2 and 1/2, serial
//! builds of their rows) and serial.h5, the index merge made of them.
inline bool thirteen_scan_banks(const std::filesystem::path& dest) {
  return shared_fixture("bank-13-scans-in-2-shards", dest, [](const std::filesystem::path& into) {
    const auto manifest = write_thirteen_manifest(into / "scans.csv");
    for (int k = 0; k < 2; ++k) {
      const Outcome r = run("build " + q(into / ("shard-" + std::to_string(k) + ".h5")) + " --manifest " +
                            q(manifest) + " --shard " + std::to_string(k) + "/2 --jobs 2");
      if (r.code != 0) {
        ADD_FAILURE() << "build --shard " << k << "/2 exited " << r.code << ":\n" << r.out;
        return false;
      }
    }
    const Outcome m =
        run("merge " + q(into / "serial.h5") + " " + q(into / "shard-0.h5") + " " + q(into / "shard-1.h5"));
    if (m.code != 0) ADD_FAILURE() << "merge exited " << m.code << ":\n" << m.out;
    return m.code == 0;
  });
}

//! The bytes of a mesh file after its header (the header names the bank it came from).
inline std::string body_of(const std::filesystem::path& ply) {
  std::ifstream in(ply, std::ios::binary);
  const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t at = all.find("end_header\n");
  return at == std::string::npos ? all : all.substr(at);
}

//! Reconstitutes `id` from both banks into `dir`; expects the same vertices and faces, byte for byte.
inline void expect_same_reconstitution(const std::filesystem::path& a, const std::filesystem::path& b,
                                       const std::string& id, const std::filesystem::path& dir) {
  const auto from_a = dir / (id + ".a.ply"), from_b = dir / (id + ".b.ply");
  const Outcome ra = run("reconstitute " + q(a) + " --skin " + id + " -o " + q(from_a));
  ASSERT_EQ(ra.code, 0) << ra.out;
  const Outcome rb = run("reconstitute " + q(b) + " --skin " + id + " -o " + q(from_b));
  ASSERT_EQ(rb.code, 0) << rb.out;
  const std::string x = body_of(from_a), y = body_of(from_b);
  EXPECT_GT(x.size(), 100000u) << id;
  EXPECT_TRUE(x == y) << id << ": reconstituted differently from " << a << " and " << b;
  std::filesystem::remove(from_a);
  std::filesystem::remove(from_b);
}

//! A python3 with h5py, or "" (the first python3 on PATH may be a virtualenv without it).
inline std::string python_with_h5py() {
  for (const char* python : {"python3", "/usr/bin/python3"})
    if (std::system((std::string(python) + " -c 'import h5py' 2>/dev/null").c_str()) == 0) return python;
  return {};
}

//! The subject ids h5py lists in the bank (run from another folder: its links must resolve from the
//! bank's own folder), one per line.
inline Outcome h5py_subjects(const std::filesystem::path& bank) {
  const std::string python = python_with_h5py();
  if (python.empty()) return {127, "python3 with h5py (Debian python3-h5py) is not installed"};
  const std::string cmd = "cd / && " + python +
                          " -c \"import h5py, sys; f = h5py.File(sys.argv[1], 'r'); "
                          "print('\\n'.join(k for k in f['subjects'] if 'skin' in f['subjects'][k]))\" " +
                          q(std::filesystem::absolute(bank)) + " 2>&1";
  return run_shell(cmd);
}

inline std::string joined_lines(const std::vector<std::string>& ids) {
  std::string s;
  for (const std::string& id : ids) s += id + "\n";
  return s;
}

}  // namespace skinbank::testing
