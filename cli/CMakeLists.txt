# The `distinct` command-line tool.
add_executable(distinct_cli main.cpp output.cpp options.cpp describe.cpp generate.cpp init.cpp ingest.cpp classify.cpp
  inspect.cpp remove.cpp sql.cpp recompute.cpp demo.cpp retrieve.cpp plot.cpp export.cpp icons.cpp simplify.cpp gallery.cpp)
set_target_properties(distinct_cli PROPERTIES OUTPUT_NAME distinct)
target_link_libraries(distinct_cli PRIVATE distinct CLI11::CLI11)
# Header-only helpers shared with the engine (util/atomic_file.h: output files never half written).
target_include_directories(distinct_cli PRIVATE ${PROJECT_SOURCE_DIR}/engine)
distinct_target_flags(distinct_cli)
