#pragma once
// The error hierarchy of skinbank. Every library entry point throws one of these (or a std exception
// from the standard library itself, e.g. std::bad_alloc); `assert` is used only for internal invariants.
#include <cstdint>
#include <stdexcept>
#include <string>

namespace skinbank {

//! Base of all skinbank errors; what() is a complete, user-facing sentence.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! A caller passed arguments that violate a documented precondition (bad option, wrong counts, NaN).
class InvalidInput : public Error {
 public:
  using Error::Error;
};

//! A scan the fit refuses: no face was found in it, or the fitted base model failed the fit-quality
//! check. what() names the scan and says what to do (give its landmarks, or force the fit).
class FitRefused : public InvalidInput {
 public:
  using InvalidInput::InvalidInput;
};

//! A file is malformed. The message names the file and the byte offset or line of the problem.
class FormatError : public Error {
 public:
  //! Where the problem is: a byte offset (binary files) or a 1-based line (text files).
  enum class Unit { Byte, Line };
  FormatError(std::string file, Unit unit, std::uint64_t position, const std::string& problem)
      : Error(file + ": " + (unit == Unit::Byte ? "byte " : "line ") + std::to_string(position) + ": " +
              problem),
        file_(std::move(file)),
        unit_(unit),
        position_(position) {}
  //! A problem with the file as a whole (no position applies, e.g. it cannot be opened).
  FormatError(std::string file, const std::string& problem)
      : Error(file + ": " + problem), file_(std::move(file)) {}

  const std::string& file() const { return file_; }
  Unit unit() const { return unit_; }
  std::uint64_t position() const { return position_; }

 private:
  std::string file_;
  Unit unit_ = Unit::Byte;
  std::uint64_t position_ = 0;
};

//! The skin bank cannot be opened, read or written (missing subject, corrupt dataset, locked, I/O).
class StoreError : public Error {
 public:
  using Error::Error;
};

//! A numerical method failed (singular RBF system, no convergence, degenerate alignment).
class SolverError : public Error {
 public:
  using Error::Error;
};

}  // namespace skinbank
