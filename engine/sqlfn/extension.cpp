// The loadable SQLite extension libdistinct_sqlite.so (docs/sql-functions.md): the functions
// of distinct/sql_functions.h for the stock sqlite3 shell (`.load libdistinct_sqlite`) or any
// binding that loads extensions (Python: conn.enable_load_extension(True);
// conn.load_extension(path)). Entry point sqlite3_distinctsqlite_init, the name SQLite derives
// from the file name, so no entry point needs to be given. The functions call the system
// libsqlite3 this library links, which is the one Debian's sqlite3 shell and Python's sqlite3
// module use; a host with its own statically linked SQLite would need them built against its
// copy.
#include <sqlite3ext.h>
SQLITE_EXTENSION_INIT1

#include "distinct/sql_functions.h"

extern "C" __attribute__((visibility("default"))) int sqlite3_distinctsqlite_init(sqlite3* db, char** error,
                                                                                  const sqlite3_api_routines* api) {
  SQLITE_EXTENSION_INIT2(api);
  return distinct::register_sql_functions(db, error);
}
