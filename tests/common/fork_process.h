#pragma once
// fork() for tests whose child runs library code. TBB's worker threads do not survive a fork, and a
// child that starts a parallel algorithm while the parent's scheduler has workers can wait for them
// forever (seen: BankCrash's killed writer, hung in its chunk encoding's tbb::parallel_for). So the
// parent's workers are finished first, as oneTBB documents for forking (tbb::finalize on a
// task_scheduler_handle): the child, and the parent after it, start schedulers of their own.
#include <oneapi/tbb/global_control.h>
#include <unistd.h>

#include <new>
#include <stdexcept>

namespace skinbank::testing {

//! ::fork() once no TBB worker thread runs. \throw std::runtime_error if TBB cannot finish them
//! (another thread in a parallel algorithm, or a global_control alive).
inline pid_t fork_process() {
  tbb::task_scheduler_handle handle{tbb::attach{}};
  if (!tbb::finalize(handle, std::nothrow))
    throw std::runtime_error("fork_process: TBB's worker threads could not be finished before fork()");
  return ::fork();
}

}  // namespace skinbank::testing
