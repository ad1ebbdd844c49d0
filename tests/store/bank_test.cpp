#include "store/bank.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <random>

#include "tests/common/fork_process.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

TEST(Bank, CreateThenOpenReadOnly) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  {
    Bank bank = Bank::create(path, small_template());
    EXPECT_EQ(bank.path(), path);
  }
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".lock")) << "a finished writer removes its lock file";
  Bank bank = Bank::open(path, OpenMode::ReadOnly);
  EXPECT_TRUE(bank.list().empty());
  EXPECT_FALSE(bank.contains("igea"));
}

TEST(Bank, CreateRefusesAnExistingFile) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  Bank::create(path, small_template());
  const std::string message = store_error_of([&] { Bank::create(path, small_template()); });
  EXPECT_NE(message.find("already exists"), std::string::npos) << message;
}

TEST(Bank, OpenOrCreateCreatesOnceThenOpens) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  {
    Bank bank = Bank::open_or_create(path, small_template());
    add_subject(bank, make_subject("a", 10, 5, 1));
  }
  TemplateRecord other = small_template();
  other.source = "other.obj";
  Bank bank = Bank::open_or_create(path, other);
  EXPECT_EQ(bank.read_template().source, "canonical_face_model.obj") << "an existing bank keeps its template";
  EXPECT_EQ(bank.list(), std::vector<std::string>{"a"});
}

TEST(Bank, TemplateRoundTripIsBitIdentical) {
  TempDir dir;
  const TemplateRecord t = small_template();
  Bank::create(dir / "bank.h5", t);
  const TemplateRecord back = Bank::open(dir / "bank.h5", OpenMode::ReadOnly).read_template();
  EXPECT_TRUE(same_bytes(back.mesh.vertices, t.mesh.vertices));
  EXPECT_TRUE(same_bytes(back.mesh.faces, t.mesh.faces));
  EXPECT_EQ(back.landmark_names, t.landmark_names);
  EXPECT_EQ(back.landmark_vertices, t.landmark_vertices);
  EXPECT_EQ(back.source, t.source);
}

TEST(Bank, TemplateWithoutLandmarksRoundTrips) {
  TempDir dir;
  TemplateRecord t = small_template();
  t.landmark_names.clear();
  t.landmark_vertices.clear();
  Bank::create(dir / "bank.h5", t);
  const TemplateRecord back = Bank::open(dir / "bank.h5", OpenMode::ReadOnly).read_template();
  EXPECT_TRUE(back.landmark_names.empty());
  EXPECT_TRUE(back.landmark_vertices.empty());
  EXPECT_TRUE(same_bytes(back.mesh.vertices, t.mesh.vertices));
}

TEST(Bank, CreateRejectsTemplateWithBadLandmark) {
  TempDir dir;
  TemplateRecord t = small_template();
  t.landmark_vertices[1] = 99;
  EXPECT_THROW(Bank::create(dir / "bank.h5", t), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir / "bank.h5"));
}

TEST(Bank, TheTemplatesMouthClosureRoundTripsAndABankWithoutOneReadsEmpty) {
  TempDir dir;
  TemplateRecord t = small_template();
  ASSERT_GE(t.mesh.faces.size(), 2u);
  t.mouth_closure = {0, std::uint32_t(t.mesh.faces.size() - 1)};
  Bank::create(dir / "with.h5", t);
  EXPECT_EQ(Bank::open(dir / "with.h5", OpenMode::ReadOnly).read_template().mouth_closure, t.mouth_closure);
  t.mouth_closure.clear();  // as in a bank made before the closure was kept
  Bank::create(dir / "without.h5", t);
  EXPECT_TRUE(Bank::open(dir / "without.h5", OpenMode::ReadOnly).read_template().mouth_closure.empty());
}

TEST(Bank, CreateRejectsAMouthClosureFaceOutsideTheTemplate) {
  TempDir dir;
  TemplateRecord t = small_template();
  t.mouth_closure = {std::uint32_t(t.mesh.faces.size())};
  try {
    Bank::create(dir / "bank.h5", t);
    FAIL() << "a closure face past the template's faces was stored";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("mouth closure face"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "bank.h5"));
}

// A new bank at dir/bank.h5 holding `s`, closed and opened again to be read.
Bank reopened_with(const TempDir& dir, const SyntheticSubject& s) {
  {
    Bank bank = Bank::create(dir / "bank.h5", small_template());
    add_subject(bank, s);
  }
  return Bank::open(dir / "bank.h5", OpenMode::ReadOnly);
}

TEST(Bank, SubjectRoundTripIsBitIdentical) {
  TempDir dir;
  const auto s = make_subject("igea", 300001, 600007, 42);
  Bank bank = reopened_with(dir, s);
  EXPECT_EQ(bank.list(), std::vector<std::string>{"igea"});
  expect_subject_identical(bank, s);
  expect_subject_identical(bank, s, 65536);  // chunk-aligned pieces too
}

// Reconstitution reads the unmapped list block after block, each range starting where the last
// ended, mostly inside a chunk; the reader keeps the chunk a range ends in. Ranges that go on, that
// jump back into an earlier chunk, or forward past the one held, all read what a whole read does.
TEST(Bank, UnmappedRangesReadOneAfterAnotherMatchTheWholeList) {
  TempDir dir;
  const auto s = make_subject("igea", 400003, 10, 7);
  Bank bank = reopened_with(dir, s);
  SubjectReader reader = bank.open_subject("igea");
  const std::size_t n = reader.unmapped_count();
  ASSERT_GT(n, 40000u);  // several chunks
  std::vector<std::uint32_t> whole_vertex(n);
  std::vector<Vec3f> whole_position(n);
  bank.open_subject("igea").read_unmapped(0, whole_vertex, whole_position);
  const auto read_range = [&](std::size_t first, std::size_t count) {
    std::vector<std::uint32_t> vertex(count);
    std::vector<Vec3f> position(count);
    reader.read_unmapped(first, vertex, position);
    const bool same =
        std::equal(vertex.begin(), vertex.end(), whole_vertex.begin() + std::ptrdiff_t(first)) &&
        (count == 0 ||  // an empty vector's data() may be null, which memcmp must not be given
         std::memcmp(position.data(), whole_position.data() + first, count * sizeof(Vec3f)) == 0);
    EXPECT_TRUE(same) << "rows [" << first << ", " << first + count << ")";
  };
  std::size_t first = 0;
  for (const std::size_t piece : {1u, 7u, 16383u, 16385u, 3u, 40000u, 2u, 16384u})
    if (first + piece <= n) {
      read_range(first, piece);
      first += piece;
    }
  read_range(5, 20000);          // back into an earlier chunk
  read_range(n - 3, 3);          // the last rows, past the chunk held
  read_range(first, n - first);  // on to the end from where the pieces stopped
  read_range(100, 0);
}

TEST(Bank, EmptySubjectRoundTrips) {
  TempDir dir;
  const auto s = make_subject("empty", 0, 0, 3);
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  add_subject(bank, s);
  expect_subject_identical(bank, s);
}

TEST(Bank, ListIsSortedAndIgnoresStaging) {
  TempDir dir;
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  for (const char* id : {"m26", "f18", "Zeta", "a.b-c_1"}) add_subject(bank, make_subject(id, 100, 50, 7));
  SubjectWriter open_writer = bank.begin_subject(make_subject("pending", 10, 0, 8).header, false);
  EXPECT_EQ(bank.list(), (std::vector<std::string>{"Zeta", "a.b-c_1", "f18", "m26"}));
  EXPECT_FALSE(bank.contains("pending"));
  EXPECT_TRUE(bank.contains("f18"));
  EXPECT_FALSE(bank.contains("../f18"));
}

TEST(Bank, DuplicateIdIsRefusedWithReplaceHint) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  Bank bank = Bank::create(path, small_template());
  const auto s = make_subject("igea", 1000, 2000, 1);
  add_subject(bank, s);
  const std::string message = store_error_of([&] { bank.begin_subject(s.header, false); });
  EXPECT_EQ(message, "subject 'igea' already exists in " + path.string() + " (use `replace`)");
  expect_subject_identical(bank, s);
}

TEST(Bank, ReplaceSwapsInTheNewSubjectAndDropsTheOld) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto old_subject = make_subject("igea", 200000, 300000, 1);
  const auto other = make_subject("other", 5000, 9000, 2);
  const auto new_subject = make_subject("igea", 70000, 1000, 99);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, old_subject);
    add_subject(bank, other);
    add_subject(bank, new_subject, /*replace=*/true);
    expect_subject_identical(bank, new_subject);
  }
  {
    Bank bank = Bank::open(path, OpenMode::ReadOnly);
    EXPECT_EQ(bank.list(), (std::vector<std::string>{"igea", "other"}));
    expect_subject_identical(bank, new_subject);
    expect_subject_identical(bank, other);
    EXPECT_EQ(bank.info("igea").vertex_count, 70000u);
  }

  // Nothing of the old subject is reachable: /staging is empty and /subjects/igea is the new one.
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  H5G_info_t staging{};
  ASSERT_GE(H5Gget_info_by_name(file, "/staging", &staging, H5P_DEFAULT), 0);
  EXPECT_EQ(staging.nlinks, 0u);
  H5Fclose(file);
}

TEST(Bank, RemoveDeletesTheSubject) {
  TempDir dir;
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  const auto a = make_subject("a", 100, 10, 1);
  const auto b = make_subject("b", 100, 10, 2);
  add_subject(bank, a);
  add_subject(bank, b);
  bank.remove("a");
  EXPECT_EQ(bank.list(), std::vector<std::string>{"b"});
  const std::string message = store_error_of([&] { bank.remove("a"); });
  EXPECT_NE(message.find("subject 'a' not found"), std::string::npos) << message;
  expect_subject_identical(bank, b);
}

TEST(Bank, InvalidIdsAreRefused) {
  TempDir dir;
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  for (const std::string& id :
       {std::string(), std::string("a/b"), std::string("a b"), std::string(129, 'x'), std::string("ü")}) {
    auto s = make_subject(id, 1, 0, 1);
    const std::string message = store_error_of([&] { bank.begin_subject(s.header, false); });
    EXPECT_NE(message.find("invalid subject id"), std::string::npos) << message;
  }
  add_subject(bank, make_subject(std::string(128, 'x'), 1, 0, 1));
  EXPECT_TRUE(bank.contains(std::string(128, 'x')));
  const std::string message = store_error_of([&] { bank.info("no/such"); });
  EXPECT_NE(message.find("invalid subject id"), std::string::npos) << message;
}

TEST(Bank, InfoOfAMissingSubjectNamesIt) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  Bank bank = Bank::create(path, small_template());
  // The bank's name first, as every error of the command line starts with the file it is about.
  EXPECT_EQ(store_error_of([&] { bank.info("ghost"); }),
            path.string() + ": subject 'ghost' not found in the bank");
  EXPECT_EQ(store_error_of([&] { bank.open_subject("ghost"); }),
            path.string() + ": subject 'ghost' not found in the bank");
}

TEST(Bank, AppendBeyondVertexCountIsRefused) {
  TempDir dir;
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  auto s = make_subject("s", 1000, 0, 5);
  s.header.info.vertex_count = 999;
  SubjectWriter writer = bank.begin_subject(s.header, false);
  std::size_t cursor = 0;
  writer.append_skin(std::span(s.tuples).first(600), unmapped_of(s, 0, 600, cursor));
  const std::string message = store_error_of(
      [&] { writer.append_skin(std::span(s.tuples).subspan(600, 400), unmapped_of(s, 600, 400, cursor)); });
  EXPECT_NE(message.find("more than vertex_count 999"), std::string::npos) << message;
}

TEST(Bank, UnmappedPositionsMustMatchTheUnmappedTuples) {
  TempDir dir;
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  auto s = make_subject("s", 1000, 0, 5);
  SubjectWriter writer = bank.begin_subject(s.header, false);
  std::size_t cursor = 0;
  auto positions = unmapped_of(s, 0, 500, cursor);
  ASSERT_GT(positions.size(), 1u);
  const std::string message = store_error_of(
      [&] { writer.append_skin(std::span(s.tuples).first(500), positions.first(positions.size() - 1)); });
  EXPECT_NE(message.find("unmapped positions"), std::string::npos) << message;
}

TEST(Bank, CommitChecksTheTotals) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto s = make_subject("s", 5000, 7000, 5);
  const auto with = [&](auto change) {
    SubjectInfo info = s.info();
    change(info);
    Bank bank = Bank::open(path, OpenMode::ReadWrite);
    SubjectWriter writer = bank.begin_subject(s.header, false);
    append_all(writer, s, [] {});
    return store_error_of([&] { writer.commit(info); });
  };
  Bank::create(path, small_template());
  EXPECT_NE(with([](SubjectInfo& i) { i.triangle_count += 1; }).find("triangle_count is 7001 but 7000"),
            std::string::npos);
  EXPECT_NE(with([](SubjectInfo& i) { i.mapped_count -= 1; }).find("mapped_count"), std::string::npos);
  EXPECT_NE(with([](SubjectInfo& i) { i.vertex_count -= 1; }).find("vertex_count is 4999 but 5000"),
            std::string::npos);
  EXPECT_NE(with([](SubjectInfo& i) { i.covered_count = i.vertex_count + 1; }).find("covered_count"),
            std::string::npos);
  // Too few tuples: the header's vertex_count was 5000 but only part was appended.
  {
    Bank bank = Bank::open(path, OpenMode::ReadWrite);
    SubjectWriter writer = bank.begin_subject(s.header, false);
    std::size_t cursor = 0;
    writer.append_skin(std::span(s.tuples).first(10), unmapped_of(s, 0, 10, cursor));
    const std::string message = store_error_of([&] { writer.commit(s.info()); });
    EXPECT_NE(message.find("vertex_count is 5000 but 10"), std::string::npos) << message;
  }
  Bank bank = Bank::open(path, OpenMode::ReadOnly);
  EXPECT_TRUE(bank.list().empty()) << "no failed commit became visible";
}

TEST(Bank, FacesOutsideTheScanAreRefused) {
  TempDir dir;
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  auto s = make_subject("s", 100, 0, 5);
  SubjectWriter writer = bank.begin_subject(s.header, false);
  const std::vector<Tri> bad = {{0, 1, 2}, {0, 100, 2}};
  EXPECT_THROW(writer.append_faces(bad), InvalidInput);
}

TEST(Bank, ReadRangesAreValidated) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  Bank bank = Bank::create(path, small_template());
  const auto s = make_subject("s", 1000, 500, 5);
  add_subject(bank, s);
  SubjectReader reader = bank.open_subject("s");
  std::vector<SkinTuple> tuples(10);
  reader.read_skin(990, tuples);
  EXPECT_TRUE(std::equal(tuples.begin(), tuples.end(), s.tuples.begin() + 990,
                         [](auto& a, auto& b) { return std::memcmp(&a, &b, sizeof a) == 0; }));
  const std::string message = store_error_of([&] { reader.read_skin(991, tuples); });
  EXPECT_EQ(message, path.string() + ": skin rows [991, 1001) are outside the 1000 rows of subject 's'");
  std::vector<Tri> faces(1);
  EXPECT_THROW(reader.read_faces(500, faces), StoreError);
  EXPECT_THROW(reader.read_faces(std::uint64_t(-1), faces), StoreError);
  std::vector<std::uint32_t> vertex(2);
  std::vector<Vec3f> position(1);
  EXPECT_THROW(reader.read_unmapped(0, vertex, position), StoreError);
  std::vector<Vec3f> position2(2);
  EXPECT_THROW(reader.read_unmapped(reader.unmapped_count() - 1, vertex, position2), StoreError);
}

TEST(Bank, ReadOnlyBankRefusesWrites) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  Bank::create(path, small_template());
  Bank bank = Bank::open(path, OpenMode::ReadOnly);
  EXPECT_NE(
      store_error_of([&] { bank.begin_subject(make_subject("x", 1, 0, 1).header, false); }).find("read-only"),
      std::string::npos);
}

TEST(Bank, ReaderOutlivesItsBank) {
  TempDir dir;
  const auto s = make_subject("s", 70000, 10, 5);
  {
    Bank bank = Bank::create(dir / "bank.h5", small_template());
    add_subject(bank, s);
  }
  std::optional<SubjectReader> reader;
  {
    Bank bank = Bank::open(dir / "bank.h5", OpenMode::ReadOnly);
    reader.emplace(bank.open_subject("s"));
  }
  std::vector<SkinTuple> tuples(s.tuples.size());
  reader->read_skin(0, tuples);
  EXPECT_TRUE(same_bytes(tuples, s.tuples));
}

TEST(Bank, OpeningAMissingFileFails) {
  TempDir dir;
  const auto path = dir / "nope.h5";
  EXPECT_EQ(store_error_of([&] { Bank::open(path, OpenMode::ReadOnly); }),
            "bank " + path.string() + " does not exist");
  EXPECT_EQ(store_error_of([&] { Bank::open(path, OpenMode::ReadWrite); }),
            "bank " + path.string() + " does not exist");
}

TEST(Bank, OpeningRandomBytesFails) {
  TempDir dir;
  const auto path = dir / "random.h5";
  {
    std::ofstream out(path, std::ios::binary);
    std::mt19937 rng(1);
    for (int i = 0; i < 100000; ++i) out.put(char(rng()));
  }
  for (OpenMode mode : {OpenMode::ReadOnly, OpenMode::ReadWrite}) {
    EXPECT_EQ(store_error_of([&] { Bank::open(path, mode); }),
              path.string() + " is not a skinbank bank: it is not an HDF5 file");
  }
  std::ofstream(dir / "empty.h5").close();
  EXPECT_NE(
      store_error_of([&] { Bank::open(dir / "empty.h5", OpenMode::ReadOnly); }).find("not an HDF5 file"),
      std::string::npos);
}

TEST(Bank, OpeningAnHdf5FileThatIsNotABankFails) {
  TempDir dir;
  const auto path = dir / "other.h5";
  hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  H5Fclose(file);
  const std::string message = store_error_of([&] { Bank::open(path, OpenMode::ReadOnly); });
  EXPECT_EQ(message, path.string() + " is an HDF5 file but not a skinbank bank (no root attribute 'format')");
}

//! Rewrites the root attribute layout_version of a closed bank.
void set_layout_version(const std::filesystem::path& path, int version) {
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t attr = H5Aopen(file, "layout_version", H5P_DEFAULT);
  ASSERT_GE(attr, 0);
  ASSERT_GE(H5Awrite(attr, H5T_NATIVE_INT, &version), 0);
  H5Aclose(attr);
  H5Fclose(file);
}

TEST(Bank, NewerLayoutVersionIsRefused) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  Bank::create(path, small_template());
  set_layout_version(path, 2);
  const std::string message = store_error_of([&] { Bank::open(path, OpenMode::ReadOnly); });
  EXPECT_NE(message.find("has layout_version 2, newer than this skinbank reads (1)"), std::string::npos)
      << message;
}

TEST(Bank, SecondWriterInTheSameProcessIsRefused) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  Bank writer = Bank::create(path, small_template());
  const std::string message = store_error_of([&] { Bank::open(path, OpenMode::ReadWrite); });
  EXPECT_EQ(message.rfind("bank " + path.string() + " is locked by pid " + std::to_string(::getpid()), 0), 0u)
      << message;
  // Readers do not lock.
  EXPECT_TRUE(Bank::open(path, OpenMode::ReadOnly).list().empty());
}

TEST(Bank, SecondWriterInAnotherProcessIsRefusedWithItsPid) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto s = make_subject("s", 1000, 100, 1);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, s);
  }
  int ready[2], done[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(done), 0);
  const pid_t child = skinbank::testing::fork_process();
  ASSERT_GE(child, 0);
  if (child == 0) {
    int status = 0;
    try {
      Bank bank = Bank::open(path, OpenMode::ReadWrite);
      char c = 'r';
      if (::write(ready[1], &c, 1) != 1) status = 2;
      if (::read(done[0], &c, 1) != 1) status = 3;
    } catch (...) {
      status = 1;
    }
    ::_exit(status);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  const std::string message = store_error_of([&] { Bank::open(path, OpenMode::ReadWrite); });
  EXPECT_EQ(message.rfind("bank " + path.string() + " is locked by pid " + std::to_string(child), 0), 0u)
      << message;
  {
    // A reader works while the other process holds the writer lock and HDF5's own file lock.
    Bank reader = Bank::open(path, OpenMode::ReadOnly);
    expect_subject_identical(reader, s);
  }
  ASSERT_EQ(::write(done[1], &c, 1), 1);
  int status = -1;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_NO_THROW(Bank::open(path, OpenMode::ReadWrite));
  for (int fd : {ready[0], ready[1], done[0], done[1]}) ::close(fd);
}

}  // namespace
}  // namespace skinbank::store
