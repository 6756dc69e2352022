# The run database (SQLite) and the table printer of `rgmt stats`.
add_library(rgmt_store
  format.cc
  rows.cc
  run_db.cc
  run_db_tables.cc
  schema.cc
  sqlite_util.cc
)
add_library(rgmt::store ALIAS rgmt_store)
target_link_libraries(rgmt_store PUBLIC rgmt::util PRIVATE SQLite::SQLite3)
