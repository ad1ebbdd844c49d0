#pragma once
// Errors of code that sees no files, given the name of the input they are about.
#include <string>

#include "core/errors.h"

namespace skinbank {

//! Runs f and returns what it returns. A skinbank Error it throws whose message does not already
//! name `file` (FormatError always names its own) is thrown again, of the same kind, as
//! "<file>: <message>": the geometry code sees arrays, not files, and its errors (a singular RBF
//! system, a degenerate similarity fit) would otherwise not say which input they are about.
template <class F>
decltype(auto) with_file_context(const std::string& file, F&& f) {
  const auto named = [&](const Error& e) { return std::string(e.what()).find(file) != std::string::npos; };
  try {
    return f();
  } catch (const FormatError&) {
    throw;
  } catch (const FitRefused& e) {
    if (named(e)) throw;
    throw FitRefused(file + ": " + e.what());
  } catch (const InvalidInput& e) {
    if (named(e)) throw;
    throw InvalidInput(file + ": " + e.what());
  } catch (const StoreError& e) {
    if (named(e)) throw;
    throw StoreError(file + ": " + e.what());
  } catch (const SolverError& e) {
    if (named(e)) throw;
    throw SolverError(file + ": " + e.what());
  } catch (const Error& e) {
    if (named(e)) throw;
    throw Error(file + ": " + e.what());
  }
}

}  // namespace skinbank
