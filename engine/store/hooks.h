// What the store runs on every SQLite connection it opens, without knowing what it is: the
// SQL functions (sqlfn/register.cpp) add themselves here when the library loads, so the
// store does not depend on the stage above it (ARCHITECTURE.md, "Who may call whom").
#pragma once

struct sqlite3;

namespace distinct::detail {

// Returns SQLITE_OK or an error code, with *error set by sqlite3_mprintf (freed by the caller).
using ConnectionHook = int (*)(sqlite3* db, char** error);

// Adds a hook, run after every later open in the order added. Thread-safe; returns true (so
// a static initializer can call it).
bool add_connection_hook(ConnectionHook hook);

}  // namespace distinct::detail
