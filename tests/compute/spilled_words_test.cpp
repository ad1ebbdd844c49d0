// SpilledWords: the per-vertex words of the out-of-core clustering, kept in an unlinked temporary file.
#include "compute/spilled_words.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "core/errors.h"

namespace skinbank {
namespace {

std::uint64_t pattern(std::uint64_t i) { return i * 0x9e3779b97f4a7c15ull ^ (i >> 7); }

TEST(SpilledWords, SequentialPassesRewriteAndRandomReadsAgree) {
  SpilledWords words;
  const std::uint64_t n = 3'000'000 + 123;  // many buffers and blocks, the last ones partial
  for (std::uint64_t i = 0; i < n; ++i) words.push_back(pattern(i));
  ASSERT_EQ(words.size(), n);
  std::uint64_t seen = 0;
  bool in_order = true;
  words.for_each([&](std::span<const std::uint64_t> block) {
    for (std::uint64_t w : block) in_order &= w == pattern(seen++);
  });
  EXPECT_EQ(seen, n);
  EXPECT_TRUE(in_order);
  // Random reads before and after a rewrite (the cache must not serve stale blocks).
  for (std::uint64_t i : {std::uint64_t(0), n / 3, n - 1, std::uint64_t(1024), std::uint64_t(1023)})
    EXPECT_EQ(words[i], pattern(i)) << i;
  std::uint64_t at = 0;
  words.transform([&](std::span<std::uint64_t> block) {
    for (std::uint64_t& w : block) w = ~w + at++;
  });
  for (std::uint64_t i = 0; i < n; i += 997) ASSERT_EQ(words[i], ~pattern(i) + i) << i;
  EXPECT_EQ(words[n - 1], ~pattern(n - 1) + (n - 1));
  // Coherent access (as a scan's triangles give) misses about once per 8 KiB block.
  const std::uint64_t before = words.misses();
  std::uint64_t sum = 0;
  for (std::uint64_t i = 0; i < n; ++i) sum += words[i];
  EXPECT_NE(sum, 0u);
  EXPECT_LE(words.misses() - before, n / 1024 + 2);
}

TEST(SpilledWords, AShortArrayIsCachedWholeAndAppendsAfterReadsAreSeen) {
  SpilledWords words;
  const std::uint64_t n = 200'000 + 7;  // 196 blocks: at most 256, so cached whole
  for (std::uint64_t i = 0; i < n; ++i) words.push_back(pattern(i));
  for (std::uint64_t i = n; i-- > 0;) ASSERT_EQ(words[i], pattern(i)) << i;  // backwards: every block once
  for (std::uint64_t i = 0; i < n; i += 5) ASSERT_EQ(words[i], pattern(i)) << i;
  EXPECT_EQ(words.misses(), (n + 1023) / 1024);  // each block read once, none evicted
  // Appending after reads, past the old size and past the whole-array cache's reach.
  const std::uint64_t m = 1024 * 1024 + 3000;
  for (std::uint64_t i = n; i < m; ++i) words.push_back(pattern(i));
  for (std::uint64_t i = 0; i < m; i += 331) ASSERT_EQ(words[i], pattern(i)) << i;
  EXPECT_EQ(words[m - 1], pattern(m - 1));
}

TEST(SpilledWords, AnUnusableTemporaryDirectoryIsNamed) {
  const char* old = std::getenv("TMPDIR");
  const std::string saved = old ? old : "";
  ::setenv("TMPDIR", "/nonexistent/skinbank-tmp", 1);
  try {
    SpilledWords words;
    ADD_FAILURE() << "a temporary file in a missing directory was created";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/skinbank-tmp"), std::string::npos) << e.what();
  }
  if (old)
    ::setenv("TMPDIR", saved.c_str(), 1);
  else
    ::unsetenv("TMPDIR");
}

}  // namespace
}  // namespace skinbank
