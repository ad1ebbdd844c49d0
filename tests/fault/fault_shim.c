// An LD_PRELOAD library that makes one chosen system call on a bank's files fail, for the fault
// injection sweep (tests/cli/fault_injection_test.cpp, scripts/fault-sweep).
//
// Counted are the calls write, pwrite, fsync, fdatasync, ftruncate, close (on descriptors opened on a
// path under SKINBANK_FAULT_DIR), and open/openat/creat and rename (on such paths), across all threads
// of the process in the order they are made. Environment:
//   SKINBANK_FAULT_DIR    absolute folder whose files are counted (required; nothing is counted without)
//   SKINBANK_FAULT_AT     the call (1-based) that fails; 0 or unset: none, only counted
//   SKINBANK_FAULT_ERRNO  EIO (default), ENOSPC or EFBIG
//   SKINBANK_FAULT_LOG    a file that gets, at exit, "calls N" and, when one failed, "injected K <call>"
// A failed close still closes the descriptor (as Linux does after EIO), so that nothing leaks.
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#define MAX_FDS 65536

static char g_dir[4096];
static size_t g_dir_len;
static unsigned long g_fail_at;
static int g_errno = EIO;
static const char* g_log;
static atomic_ulong g_calls;
static atomic_int g_injected_name;  // index into kNames + 1
static atomic_ulong g_injected_at;
static atomic_uchar g_tracked[MAX_FDS];

static const char* const kNames[] = {"write", "pwrite", "fsync", "fdatasync", "ftruncate",
                                     "close", "open",   "rename"};
enum { W, PW, FS, FDS, FT, CL, OP, RN };

static void report(void) {
  if (!g_log || !g_dir_len) return;
  FILE* f = fopen(g_log, "w");
  if (!f) return;
  fprintf(f, "calls %lu\n", (unsigned long)atomic_load(&g_calls));
  const int name = atomic_load(&g_injected_name);
  if (name > 0) fprintf(f, "injected %lu %s\n", (unsigned long)atomic_load(&g_injected_at), kNames[name - 1]);
  fclose(f);
}

__attribute__((constructor)) static void setup(void) {
  const char* dir = getenv("SKINBANK_FAULT_DIR");
  if (!dir || dir[0] != '/' || strlen(dir) >= sizeof g_dir - 2) return;
  strcpy(g_dir, dir);
  g_dir_len = strlen(g_dir);
  while (g_dir_len > 1 && g_dir[g_dir_len - 1] == '/') g_dir[--g_dir_len] = '\0';
  const char* at = getenv("SKINBANK_FAULT_AT");
  g_fail_at = at ? strtoul(at, NULL, 10) : 0;
  const char* e = getenv("SKINBANK_FAULT_ERRNO");
  if (e && strcmp(e, "ENOSPC") == 0) g_errno = ENOSPC;
  if (e && strcmp(e, "EFBIG") == 0) g_errno = EFBIG;
  g_log = getenv("SKINBANK_FAULT_LOG");
  atexit(report);
}

// Whether `path` names something under the folder (relative paths against the working folder).
static int under_dir(const char* path) {
  if (!g_dir_len || !path) return 0;
  char buf[8192];
  if (path[0] != '/') {
    if (!getcwd(buf, sizeof buf / 2)) return 0;
    const size_t n = strlen(buf);
    if (n + 1 + strlen(path) + 1 > sizeof buf) return 0;
    buf[n] = '/';
    strcpy(buf + n + 1, path);
    path = buf;
  }
  return strncmp(path, g_dir, g_dir_len) == 0 && (path[g_dir_len] == '/' || path[g_dir_len] == '\0');
}

static int tracked(int fd) { return g_dir_len && fd >= 0 && fd < MAX_FDS && atomic_load(&g_tracked[fd]); }

// Counts one call; 1 when it is the one to fail (errno then set).
static int fail_now(int name) {
  const unsigned long n = atomic_fetch_add(&g_calls, 1) + 1;
  if (g_fail_at == 0 || n != g_fail_at) return 0;
  atomic_store(&g_injected_at, n);
  atomic_store(&g_injected_name, name + 1);
  errno = g_errno;
  return 1;
}

// The next definition of `name` (libc's, or a sanitizer's interceptor), looked up once.
#define NEXT(name)                        \
  static __typeof__(&name) next_##name; \
  if (!next_##name) next_##name = (__typeof__(&name))dlsym(RTLD_NEXT, #name)

ssize_t write(int fd, const void* buf, size_t n) {
  NEXT(write);
  if (tracked(fd) && fail_now(W)) return -1;
  return next_write(fd, buf, n);
}

ssize_t pwrite(int fd, const void* buf, size_t n, off_t off) {
  NEXT(pwrite);
  if (tracked(fd) && fail_now(PW)) return -1;
  return next_pwrite(fd, buf, n, off);
}

ssize_t pwrite64(int fd, const void* buf, size_t n, off_t off) {
  NEXT(pwrite64);
  if (tracked(fd) && fail_now(PW)) return -1;
  return next_pwrite64(fd, buf, n, off);
}

int fsync(int fd) {
  NEXT(fsync);
  if (tracked(fd) && fail_now(FS)) return -1;
  return next_fsync(fd);
}

int fdatasync(int fd) {
  NEXT(fdatasync);
  if (tracked(fd) && fail_now(FDS)) return -1;
  return next_fdatasync(fd);
}

int ftruncate(int fd, off_t length) {
  NEXT(ftruncate);
  if (tracked(fd) && fail_now(FT)) return -1;
  return next_ftruncate(fd, length);
}

int ftruncate64(int fd, off_t length) {
  NEXT(ftruncate64);
  if (tracked(fd) && fail_now(FT)) return -1;
  return next_ftruncate64(fd, length);
}

int close(int fd) {
  NEXT(close);
  const int was = tracked(fd);
  if (was) atomic_store(&g_tracked[fd], 0);
  const int r = next_close(fd);
  if (was && fail_now(CL)) return -1;
  return r;
}

static int opened(int fd, const char* path) {
  if (fd >= 0 && fd < MAX_FDS) atomic_store(&g_tracked[fd], (unsigned char)under_dir(path));
  return fd;
}

static int open_flags_mode(int flags, va_list ap) { return (flags & (O_CREAT | O_TMPFILE)) ? va_arg(ap, int) : 0; }

int open(const char* path, int flags, ...) {
  NEXT(open);
  va_list ap;
  va_start(ap, flags);
  const int mode = open_flags_mode(flags, ap);
  va_end(ap);
  if (under_dir(path) && fail_now(OP)) return -1;
  return opened(next_open(path, flags, mode), path);
}

int open64(const char* path, int flags, ...) {
  NEXT(open64);
  va_list ap;
  va_start(ap, flags);
  const int mode = open_flags_mode(flags, ap);
  va_end(ap);
  if (under_dir(path) && fail_now(OP)) return -1;
  return opened(next_open64(path, flags, mode), path);
}

int openat(int dirfd, const char* path, int flags, ...) {
  NEXT(openat);
  va_list ap;
  va_start(ap, flags);
  const int mode = open_flags_mode(flags, ap);
  va_end(ap);
  // Relative to a folder descriptor: not counted (the code under test opens by path).
  const int counted = (path[0] == '/' || dirfd == AT_FDCWD) && under_dir(path);
  if (counted && fail_now(OP)) return -1;
  const int fd = next_openat(dirfd, path, flags, mode);
  if (counted) return opened(fd, path);
  if (fd >= 0 && fd < MAX_FDS) atomic_store(&g_tracked[fd], 0);
  return fd;
}

int openat64(int dirfd, const char* path, int flags, ...) {
  NEXT(openat64);
  va_list ap;
  va_start(ap, flags);
  const int mode = open_flags_mode(flags, ap);
  va_end(ap);
  const int counted = (path[0] == '/' || dirfd == AT_FDCWD) && under_dir(path);
  if (counted && fail_now(OP)) return -1;
  const int fd = next_openat64(dirfd, path, flags, mode);
  if (counted) return opened(fd, path);
  if (fd >= 0 && fd < MAX_FDS) atomic_store(&g_tracked[fd], 0);
  return fd;
}

int creat(const char* path, mode_t mode) { return open(path, O_CREAT | O_WRONLY | O_TRUNC, mode); }

int rename(const char* from, const char* to) {
  NEXT(rename);
  if ((under_dir(from) || under_dir(to)) && fail_now(RN)) return -1;
  return next_rename(from, to);
}

int renameat(int fromfd, const char* from, int tofd, const char* to) {
  NEXT(renameat);
  if (((fromfd == AT_FDCWD || from[0] == '/') && under_dir(from)) ||
      ((tofd == AT_FDCWD || to[0] == '/') && under_dir(to))) {
    if (fail_now(RN)) return -1;
  }
  return next_renameat(fromfd, from, tofd, to);
}
