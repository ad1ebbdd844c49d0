#pragma once
// How a long operation tells its caller what it is doing: stages, units done, warnings, the parts of a
// batch that failed. The command line draws a progress line from it; the Python module and the tests
// use the quiet default.
#include <cstdint>
#include <string>

namespace skinbank::pipeline {

class Progress {
 public:
  virtual ~Progress() = default;
  //! A new stage begins: `label` says what is done, `total` how many units it has (0 = unknown).
  virtual void set_label(const std::string& label, std::uint64_t total = 0);
  //! n more units of the current stage are done. May be called from any thread.
  virtual void advance(std::uint64_t n);
  //! Something the user should know that does not stop the operation (one line, without a
  //! "warning:" prefix). The default writes "warning: <message>" to stderr.
  virtual void warn(const std::string& message);
  //! One part of a batch failed and the batch goes on (a build row, an augment manifest's job): one line
  //! naming the part and the problem. The failure is in the operation's result too; the default shows
  //! nothing.
  virtual void failed(const std::string& problem);
};

//! A Progress that shows nothing (warnings still go to stderr).
Progress& quiet_progress();

}  // namespace skinbank::pipeline
