// The fault-injecting VFS of fault_vfs.h: a sqlite3_vfs whose files wrap the default VFS's
// files (https://sqlite.org/c3ref/vfs.html, https://sqlite.org/c3ref/io_methods.html).
// Memory-mapped reads (xFetch) are declined so every page read passes xRead and can fail.
#include "fault_vfs.h"

#include <sqlite3.h>

#include <atomic>
#include <cstring>

namespace fault {
namespace {

struct State {
  sqlite3_vfs* real = nullptr;
  std::atomic<int> kind{0};
  std::atomic<std::size_t> fail_at{0};
  std::atomic<std::size_t> writes{0}, syncs{0}, reads{0}, injected{0};
};
State state;

// True when this operation (the count-th of its kind) must fail.
bool trip(Kind kind, std::size_t count) {
  const std::size_t at = state.fail_at.load();
  const Kind armed = static_cast<Kind>(state.kind.load());
  const bool same = armed == kind || (armed == Kind::full && kind == Kind::write);
  if (at == 0 || !same || count < at) return false;
  ++state.injected;
  return true;
}

struct File {
  sqlite3_file base;  // must be first: SQLite sees a File* as a sqlite3_file*
  sqlite3_file* real;
};

sqlite3_file* real_of(sqlite3_file* f) { return reinterpret_cast<File*>(f)->real; }

int x_close(sqlite3_file* f) {
  sqlite3_file* r = real_of(f);
  const int rc = r->pMethods ? r->pMethods->xClose(r) : SQLITE_OK;
  sqlite3_free(r);
  return rc;
}
int x_read(sqlite3_file* f, void* buf, int amount, sqlite3_int64 offset) {
  if (trip(Kind::read, ++state.reads)) return SQLITE_IOERR_READ;
  return real_of(f)->pMethods->xRead(real_of(f), buf, amount, offset);
}
int x_write(sqlite3_file* f, const void* buf, int amount, sqlite3_int64 offset) {
  if (trip(Kind::write, ++state.writes))
    return static_cast<Kind>(state.kind.load()) == Kind::full ? SQLITE_FULL : SQLITE_IOERR_WRITE;
  return real_of(f)->pMethods->xWrite(real_of(f), buf, amount, offset);
}
int x_truncate(sqlite3_file* f, sqlite3_int64 size) { return real_of(f)->pMethods->xTruncate(real_of(f), size); }
int x_sync(sqlite3_file* f, int flags) {
  if (trip(Kind::sync, ++state.syncs)) return SQLITE_IOERR_FSYNC;
  return real_of(f)->pMethods->xSync(real_of(f), flags);
}
int x_file_size(sqlite3_file* f, sqlite3_int64* size) { return real_of(f)->pMethods->xFileSize(real_of(f), size); }
int x_lock(sqlite3_file* f, int level) { return real_of(f)->pMethods->xLock(real_of(f), level); }
int x_unlock(sqlite3_file* f, int level) { return real_of(f)->pMethods->xUnlock(real_of(f), level); }
int x_check_reserved(sqlite3_file* f, int* out) { return real_of(f)->pMethods->xCheckReservedLock(real_of(f), out); }
int x_file_control(sqlite3_file* f, int op, void* arg) {
  return real_of(f)->pMethods->xFileControl(real_of(f), op, arg);
}
int x_sector_size(sqlite3_file* f) { return real_of(f)->pMethods->xSectorSize(real_of(f)); }
int x_device(sqlite3_file* f) { return real_of(f)->pMethods->xDeviceCharacteristics(real_of(f)); }
int x_shm_map(sqlite3_file* f, int region, int size, int extend, void volatile** p) {
  return real_of(f)->pMethods->xShmMap(real_of(f), region, size, extend, p);
}
int x_shm_lock(sqlite3_file* f, int offset, int n, int flags) {
  return real_of(f)->pMethods->xShmLock(real_of(f), offset, n, flags);
}
void x_shm_barrier(sqlite3_file* f) { real_of(f)->pMethods->xShmBarrier(real_of(f)); }
int x_shm_unmap(sqlite3_file* f, int del) { return real_of(f)->pMethods->xShmUnmap(real_of(f), del); }
int x_fetch(sqlite3_file*, sqlite3_int64, int, void** p) {
  *p = nullptr;  // no memory map: reads go through xRead
  return SQLITE_OK;
}
int x_unfetch(sqlite3_file*, sqlite3_int64, void*) { return SQLITE_OK; }

const sqlite3_io_methods methods = {
    3,           x_close,     x_read,       x_write,        x_truncate,    x_sync,       x_file_size,
    x_lock,      x_unlock,    x_check_reserved, x_file_control, x_sector_size, x_device,  x_shm_map,
    x_shm_lock,  x_shm_barrier, x_shm_unmap, x_fetch,       x_unfetch,
};

int x_open(sqlite3_vfs*, sqlite3_filename name, sqlite3_file* f, int flags, int* out_flags) {
  auto* file = reinterpret_cast<File*>(f);
  file->base.pMethods = nullptr;
  file->real = static_cast<sqlite3_file*>(sqlite3_malloc(state.real->szOsFile));
  if (!file->real) return SQLITE_NOMEM;
  std::memset(file->real, 0, std::size_t(state.real->szOsFile));
  const int rc = state.real->xOpen(state.real, name, file->real, flags, out_flags);
  if (rc != SQLITE_OK) {
    if (file->real->pMethods) file->real->pMethods->xClose(file->real);
    sqlite3_free(file->real);
    file->real = nullptr;
    return rc;
  }
  file->base.pMethods = &methods;
  return SQLITE_OK;
}
int x_delete(sqlite3_vfs*, const char* name, int sync) { return state.real->xDelete(state.real, name, sync); }
int x_access(sqlite3_vfs*, const char* name, int flags, int* out) { return state.real->xAccess(state.real, name, flags, out); }
int x_full_pathname(sqlite3_vfs*, const char* name, int n, char* out) {
  return state.real->xFullPathname(state.real, name, n, out);
}
void* x_dl_open(sqlite3_vfs*, const char* name) { return state.real->xDlOpen(state.real, name); }
void x_dl_error(sqlite3_vfs*, int n, char* msg) { state.real->xDlError(state.real, n, msg); }
void (*x_dl_sym(sqlite3_vfs*, void* h, const char* sym))(void) { return state.real->xDlSym(state.real, h, sym); }
void x_dl_close(sqlite3_vfs*, void* h) { state.real->xDlClose(state.real, h); }
int x_randomness(sqlite3_vfs*, int n, char* out) { return state.real->xRandomness(state.real, n, out); }
int x_sleep(sqlite3_vfs*, int us) { return state.real->xSleep(state.real, us); }
int x_current_time(sqlite3_vfs*, double* t) { return state.real->xCurrentTime(state.real, t); }
int x_last_error(sqlite3_vfs*, int n, char* out) { return state.real->xGetLastError(state.real, n, out); }
int x_current_time64(sqlite3_vfs*, sqlite3_int64* t) { return state.real->xCurrentTimeInt64(state.real, t); }

sqlite3_vfs vfs = {};

}  // namespace

FaultVfs::FaultVfs() {
  state.real = sqlite3_vfs_find(nullptr);
  vfs.iVersion = 2;
  vfs.szOsFile = int(sizeof(File));
  vfs.mxPathname = state.real->mxPathname;
  vfs.zName = "distinct-fault";
  vfs.xOpen = x_open;
  vfs.xDelete = x_delete;
  vfs.xAccess = x_access;
  vfs.xFullPathname = x_full_pathname;
  vfs.xDlOpen = x_dl_open;
  vfs.xDlError = x_dl_error;
  vfs.xDlSym = x_dl_sym;
  vfs.xDlClose = x_dl_close;
  vfs.xRandomness = x_randomness;
  vfs.xSleep = x_sleep;
  vfs.xCurrentTime = x_current_time;
  vfs.xGetLastError = x_last_error;
  vfs.xCurrentTimeInt64 = x_current_time64;
  sqlite3_vfs_register(&vfs, 1);
  disarm();
}

FaultVfs::~FaultVfs() {
  sqlite3_vfs_unregister(&vfs);
  sqlite3_vfs_register(state.real, 1);
}

void FaultVfs::arm(Kind kind, std::size_t n) {
  state.fail_at = 0;
  state.writes = state.syncs = state.reads = state.injected = 0;
  state.kind = static_cast<int>(kind);
  state.fail_at = n;
}

std::size_t FaultVfs::writes() const { return state.writes; }
std::size_t FaultVfs::syncs() const { return state.syncs; }
std::size_t FaultVfs::reads() const { return state.reads; }
std::size_t FaultVfs::injected() const { return state.injected; }

}  // namespace fault
