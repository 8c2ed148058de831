// A SQLite VFS shim for fault injection (in the manner of SQLite's own test_devsym.c and
// LevelDB's FaultInjectionTestEnv): it forwards to the default VFS and fails the Nth write,
// sync or read, and every later one of that kind (a full disk stays full). Installed as the
// default VFS while a FaultVfs object lives, so the engine's own connections go through it.
#pragma once

#include <cstddef>

namespace fault {

enum class Kind { write, full, sync, read };  // full: writes fail with SQLITE_FULL

class FaultVfs {
 public:
  FaultVfs();   // registers the shim as the default VFS
  ~FaultVfs();  // restores the previous default
  FaultVfs(const FaultVfs&) = delete;
  FaultVfs& operator=(const FaultVfs&) = delete;

  // From the n-th (1-based) operation of `kind` on, fail; 0 disarms. Counters restart.
  void arm(Kind kind, std::size_t n);
  void disarm() { arm(Kind::write, 0); }
  // Operations seen since the last arm() (counted whether or not armed).
  std::size_t writes() const;
  std::size_t syncs() const;
  std::size_t reads() const;
  std::size_t injected() const;  // operations failed since the last arm()
};

}  // namespace fault
