// bank_open: how long the library takes to open a bank and read from it, measured inside the process
// (no start-up of the command-line tool, no output).
//
//   bank_open BANK [--repeat N]
//
// Prints one JSON object: open_s (Bank::open read-only), list_s (the ids), info_s (the first
// subject's SubjectInfo) and subjects, each time the least of N runs.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "store/bank.h"

int main(int argc, char** argv) {
  using Clock = std::chrono::steady_clock;
  if (argc != 2 && !(argc == 4 && std::string(argv[2]) == "--repeat")) {
    std::fprintf(stderr, "usage: bank_open BANK [--repeat N]\n");
    return 2;
  }
  const int repeat = argc == 4 ? std::max(1, std::atoi(argv[3])) : 1;
  const auto since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  try {
    double open_s = 1e300, list_s = 1e300, info_s = 1e300;
    std::size_t subjects = 0;
    for (int k = 0; k < repeat; ++k) {
      Clock::time_point t = Clock::now();
      const skinbank::store::Bank bank =
          skinbank::store::Bank::open(argv[1], skinbank::store::OpenMode::ReadOnly);
      open_s = std::min(open_s, since(t));
      t = Clock::now();
      const std::vector<std::string> ids = bank.list();
      list_s = std::min(list_s, since(t));
      subjects = ids.size();
      if (ids.empty()) continue;
      t = Clock::now();
      (void)bank.info(ids.front());
      info_s = std::min(info_s, since(t));
    }
    std::printf("%s\n", nlohmann::json{{"bank", argv[1]},
                                       {"subjects", subjects},
                                       {"open_s", open_s},
                                       {"list_s", list_s},
                                       {"info_s", subjects ? info_s : 0.0}}
                            .dump()
                            .c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bank_open: %s\n", e.what());
    return 1;
  }
  return 0;
}
