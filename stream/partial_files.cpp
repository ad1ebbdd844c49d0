#include "stream/partial_files.h"

#include <limits.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstring>

namespace skinbank::stream {
namespace {

constexpr int kSlots = 64;
enum State : int { kFree = 0, kFilling = 1, kArmed = 2 };

// Fixed storage: the signal handler may run at any point, so nothing here is ever freed or moved.
struct Slot {
  std::atomic<int> state{kFree};
  char path[PATH_MAX];
};
Slot g_slots[kSlots];

void on_signal(int signo) {
  remove_partial_files();
  ::signal(signo, SIG_DFL);
  ::raise(signo);
}

}  // namespace

PartialFile::PartialFile(const std::filesystem::path& path) {
  const std::string& text = path.native();
  if (text.size() >= PATH_MAX) return;
  for (int i = 0; i < kSlots; ++i) {
    int expected = kFree;
    if (!g_slots[i].state.compare_exchange_strong(expected, kFilling)) continue;
    std::memcpy(g_slots[i].path, text.c_str(), text.size() + 1);
    g_slots[i].state.store(kArmed);
    slot_ = i;
    return;
  }
}

PartialFile::~PartialFile() {
  if (slot_ >= 0) g_slots[slot_].state.store(kFree);
}

void remove_partial_files() noexcept {
  for (Slot& s : g_slots)
    if (s.state.load() == kArmed) ::unlink(s.path);
}

void install_interrupt_cleanup() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  ::signal(SIGXFSZ, SIG_IGN);
}

}  // namespace skinbank::stream
