# Tests (doctest via ctest) and benchmark programs, grouped by what they exercise: unit/ (the
# pure stages, no database), store/ (through a Database: ingest, recompute, reads, SQL, faults,
# kills, the real data), cli/ (the command line, docs and install), python/, browser/ (the
# gallery and viewer pages), fuzz/, layering/ (the build's layer rules), mpi/, bench/
# (benchmarks, run by hand; see README; each has a smoke test here); support/ the helpers
# they share.
# A benchmark program of bench/ (NAME.cpp), linked with the library and LIBS; CBLAS: it
# includes cblas.h itself.
function(distinct_bench name)
  cmake_parse_arguments(B "CBLAS" "" "" ${ARGN})
  add_executable(${name} bench/${name}.cpp)
  target_link_libraries(${name} PRIVATE distinct ${B_UNPARSED_ARGUMENTS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/engine)
  if(B_CBLAS)
    target_include_directories(${name} PRIVATE ${DISTINCT_CBLAS_INCLUDE_DIR})
  endif()
  distinct_target_flags(${name})
endfunction()

distinct_bench(centroid_retrieval Threads::Threads)
distinct_bench(bench_describe Threads::Threads)

# Core tests: need nothing outside the repository.
find_package(doctest REQUIRED)
include(doctest)
add_executable(distinct_tests test_main.cpp unit/mesh_test.cpp unit/sample_test.cpp unit/descriptor_test.cpp unit/retrieval_test.cpp
  store/store_test.cpp unit/distinction_test.cpp store/recompute_test.cpp store/profile_free_test.cpp unit/demo_test.cpp unit/ann_test.cpp unit/ann_ivfpq_test.cpp store/read_test.cpp store/sql_functions_test.cpp unit/contract_test.cpp
  unit/retrieval_match_test.cpp unit/retrieval_query_side_test.cpp unit/retrieval_corpus_test.cpp
  unit/render_test.cpp
  unit/simplify_test.cpp
  store/hardening_test.cpp
  unit/projection_test.cpp
  store/fault_test.cpp store/fault_vfs.cpp
  unit/reuse_plan_test.cpp)
target_link_libraries(distinct_tests PRIVATE distinct doctest::doctest Eigen3::Eigen SQLite::SQLite3 ${DISTINCT_BLAS_LIBRARY}
  ${DISTINCT_LZ4_LIBRARY} OpenMP::OpenMP_CXX)
target_compile_definitions(distinct_tests PRIVATE DISTINCT_TEST_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
target_include_directories(distinct_tests PRIVATE ${PROJECT_SOURCE_DIR}/engine ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_include_directories(distinct_tests SYSTEM PRIVATE ${DISTINCT_CBLAS_INCLUDE_DIR})
distinct_target_flags(distinct_tests)
set_source_files_properties(unit/descriptor_test.cpp PROPERTIES COMPILE_OPTIONS "${DISTINCT_EIGEN_WARNING_FIX}")
doctest_discover_tests(distinct_tests)

# Real-data tests: ../shared/data beside the repository (or $DISTINCT_SHARED). Skipped (77)
# when absent, unless CI=true.
add_executable(realdata_tests store/realdata_test.cpp)
target_link_libraries(realdata_tests PRIVATE distinct doctest::doctest Threads::Threads)
target_include_directories(realdata_tests PRIVATE ${PROJECT_SOURCE_DIR}/engine ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(realdata_tests PRIVATE DISTINCT_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
distinct_target_flags(realdata_tests)
add_test(NAME realdata COMMAND realdata_tests)
# Label realdata: the sanitizer pass of .ci/run leaves it out (ASan made it ~10 minutes of the
# run; the code it runs is the core tests' code, which that pass covers).
set_tests_properties(realdata PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200 LABELS realdata)

# The installed package works for a downstream CMake project.
add_test(NAME install_consumer COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
  -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
  -DLINK_FLAGS=$<$<BOOL:${DISTINCT_SANITIZE}>:-fsanitize=address,undefined>
  -DPYTHON=$<$<AND:$<BOOL:${DISTINCT_HAVE_PYTHON}>,$<NOT:$<BOOL:${DISTINCT_SANITIZE}>>>:${Python_EXECUTABLE}>
  -DCHECK_BINARIES=$<OR:$<CONFIG:Release>,$<CONFIG:MinSizeRel>>
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/install_test.cmake)
set_tests_properties(install_consumer PROPERTIES FIXTURES_SETUP consumer_app
  PASS_REGULAR_EXPRESSION "mug_00: 16 regions at scale 0.25, classification demo \\(exact, fresh\\).*\n +1 +[0-9]+ +[01][.][0-9]+ .*\n +10 .*wrote the vertex map of [0-9]+ vertices.*installed CLI from the moved prefix: ok"
  FAIL_REGULAR_EXPRESSION "CMake Error")

# The command line: help, a generated mesh described in each format, errors on bad input.
set(cli $<TARGET_FILE:distinct_cli>)
set(scratch ${CMAKE_CURRENT_BINARY_DIR}/cli_test)
file(MAKE_DIRECTORY ${scratch})
file(WRITE ${scratch}/broken.off "OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n")
add_test(NAME cli_help COMMAND ${cli} --help)
set_tests_properties(cli_help PROPERTIES PASS_REGULAR_EXPRESSION "describe.*generate|generate.*describe")
add_test(NAME cli_generate COMMAND ${cli} generate mug ${scratch}/mug.off)
set_tests_properties(cli_generate PROPERTIES FIXTURES_SETUP mug)
add_test(NAME cli_describe_csv COMMAND ${cli} describe ${scratch}/mug.off -n 3 -s 0.5,1)
set_tests_properties(cli_describe_csv PROPERTIES FIXTURES_REQUIRED mug
  PASS_REGULAR_EXPRESSION "scale,point,x,y,z,nx,ny,nz,d0,.*d511\n0.5,0,.*\n1,2,")
add_test(NAME cli_describe_json COMMAND ${cli} describe ${scratch}/mug.off -n 2 -f json)
set_tests_properties(cli_describe_json PROPERTIES FIXTURES_REQUIRED mug
  PASS_REGULAR_EXPRESSION "\"kind\":\"hsd\",\"version\":1,.*\"dimension\":512")
add_test(NAME cli_describe_bin COMMAND ${cli} describe ${scratch}/mug.off -n 2 -f bin -o ${scratch}/mug.bin)
set_tests_properties(cli_describe_bin PROPERTIES FIXTURES_REQUIRED mug FIXTURES_SETUP mugbin)
# 8 magic + 16 header + 4 x 8 scales + 2 x 24 points + 4 x 2 x 512 x 4 values = 16488 bytes.
add_test(NAME cli_describe_bin_size COMMAND ${CMAKE_COMMAND} -DFILE=${scratch}/mug.bin -DSIZE=16488
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_size.cmake)
set_tests_properties(cli_describe_bin_size PROPERTIES FIXTURES_REQUIRED mugbin)
add_test(NAME cli_describe_broken COMMAND ${cli} describe ${scratch}/broken.off)
set_tests_properties(cli_describe_broken PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli_describe_broken_message COMMAND ${cli} describe ${scratch}/broken.off)
set_tests_properties(cli_describe_broken_message PROPERTIES
  PASS_REGULAR_EXPRESSION "broken.off: line 4: coordinate 'zero' is not a number")
add_test(NAME cli_describe_missing COMMAND ${cli} describe ${scratch}/nope.off)
set_tests_properties(cli_describe_missing PROPERTIES PASS_REGULAR_EXPRESSION "nope.off: no such file")

# Crash safety: SIGKILL an ingest child at random moments (needs the CLI).
add_executable(kill_tests test_main.cpp store/kill_test.cpp)
target_link_libraries(kill_tests PRIVATE distinct doctest::doctest)
target_include_directories(kill_tests PRIVATE ${PROJECT_SOURCE_DIR}/engine ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(kill_tests PRIVATE DISTINCT_CLI="$<TARGET_FILE:distinct_cli>")
add_dependencies(kill_tests distinct_cli)
distinct_target_flags(kill_tests)
add_test(NAME kill_ingest COMMAND kill_tests)
set_tests_properties(kill_ingest PROPERTIES TIMEOUT 900)

# The store's command line, end to end on a scratch database.
add_test(NAME cli_db_clean COMMAND ${CMAKE_COMMAND} -E rm -f ${scratch}/cli.db ${scratch}/cli.db-wal ${scratch}/cli.db-shm)
set_tests_properties(cli_db_clean PROPERTIES FIXTURES_SETUP clidb_clean)
add_test(NAME cli_init COMMAND ${cli} init ${scratch}/cli.db)
set_tests_properties(cli_init PROPERTIES FIXTURES_REQUIRED clidb_clean FIXTURES_SETUP clidb
  PASS_REGULAR_EXPRESSION "created .*cli.db \\(schema version 19\\)")
add_test(NAME cli_ingest COMMAND ${cli} ingest ${scratch}/cli.db ${scratch}/mug.off -n 4 --class mugs --json)
set_tests_properties(cli_ingest PROPERTIES FIXTURES_REQUIRED "clidb;mug" FIXTURES_SETUP clidb_mug
  PASS_REGULAR_EXPRESSION "\"added\":1,.*\"failed\":0")
add_test(NAME cli_ingest_broken COMMAND ${cli} ingest ${scratch}/cli.db ${scratch}/broken.off -n 4)
set_tests_properties(cli_ingest_broken PROPERTIES FIXTURES_REQUIRED clidb_mug WILL_FAIL TRUE)
add_test(NAME cli_ingest_broken_message COMMAND ${cli} ingest ${scratch}/cli.db ${scratch}/broken.off -n 4)
set_tests_properties(cli_ingest_broken_message PROPERTIES FIXTURES_REQUIRED clidb_mug
  PASS_REGULAR_EXPRESSION "FAILED .*broken.off: line 4")
# --sigma and --no-normalize make another parameter set, with those parameters.
add_test(NAME cli_ingest_sigma COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:distinct_cli> -DDB=${scratch}/sigma.db
  -DMESH=${scratch}/mug.off -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_ingest_sigma.cmake)
set_tests_properties(cli_ingest_sigma PROPERTIES FIXTURES_REQUIRED mug
  PASS_REGULAR_EXPRESSION "sigma\"+:1\\.5,.*normalize\"+:false")
add_test(NAME cli_ingest_no_db COMMAND ${cli} ingest ${scratch}/absent.db ${scratch}/mug.off)
set_tests_properties(cli_ingest_no_db PROPERTIES PASS_REGULAR_EXPRESSION "no such database")
add_test(NAME cli_ls_json COMMAND ${cli} ls ${scratch}/cli.db --json)
set_tests_properties(cli_ls_json PROPERTIES FIXTURES_REQUIRED clidb_mug
  PASS_REGULAR_EXPRESSION "\"name\":\"mug\",\"format\":\"off\",\"vertices\":913")
add_test(NAME cli_classes COMMAND ${cli} classes ${scratch}/cli.db -f csv)
set_tests_properties(cli_classes PROPERTIES FIXTURES_REQUIRED clidb_mug
  PASS_REGULAR_EXPRESSION "classification,class,parent,members\ndefault,mugs,,1")
add_test(NAME cli_status COMMAND ${cli} status ${scratch}/cli.db)
set_tests_properties(cli_status PROPERTIES FIXTURES_REQUIRED clidb_mug
  PASS_REGULAR_EXPRESSION "schema version 19.*1 meshes.*4 regions, 16 descriptors.*descriptors: nothing is stale")
add_test(NAME cli_status_json COMMAND ${cli} status ${scratch}/cli.db --json)
set_tests_properties(cli_status_json PROPERTIES FIXTURES_REQUIRED clidb_mug
  PASS_REGULAR_EXPRESSION "\"schema_version\":19,\"meshes\":1,")
add_test(NAME cli_sql COMMAND ${cli} sql ${scratch}/cli.db "SELECT mesh, class FROM mesh_classes" -f csv)
set_tests_properties(cli_sql PROPERTIES FIXTURES_REQUIRED clidb_mug PASS_REGULAR_EXPRESSION "mesh,class\nmug,mugs")
# Blobs print as their length in a table, as X'hex' in CSV (or as asked).
add_test(NAME cli_sql_blob_length COMMAND ${cli} sql ${scratch}/cli.db "SELECT value FROM descriptors LIMIT 1")
set_tests_properties(cli_sql_blob_length PROPERTIES FIXTURES_REQUIRED clidb_mug PASS_REGULAR_EXPRESSION "<blob 2048 bytes>")
add_test(NAME cli_sql_blob_hex COMMAND ${cli} sql ${scratch}/cli.db "SELECT x'00ff10' AS b, value FROM descriptors LIMIT 1" -f csv)
set_tests_properties(cli_sql_blob_hex PROPERTIES FIXTURES_REQUIRED clidb_mug PASS_REGULAR_EXPRESSION "b,value\nX'00FF10',X'[0-9A-F]+'")
# A later ingest without sampling options uses the database's parameter set (-n 4 above).
# The built-in database at another size: 6 classes x 3 meshes and their class list, which
# ingest + classify take as they are.
add_test(NAME cli_generate_database COMMAND sh -c "rm -rf '${scratch}/gen' && '${cli}' generate --database '${scratch}/gen' --per-class 3 --seed 7 && ls '${scratch}/gen/meshes' | wc -l && wc -l < '${scratch}/gen/classes.txt' && '${cli}' init '${scratch}/gen/g.db' >/dev/null && '${cli}' ingest '${scratch}/gen/g.db' '${scratch}/gen/meshes' -n 4 >/dev/null && '${cli}' classify '${scratch}/gen/g.db' --list '${scratch}/gen/classes.txt' --name demo")
set_tests_properties(cli_generate_database PROPERTIES
  PASS_REGULAR_EXPRESSION "wrote 18 meshes \\(3 per class, seed 7\\).*\n18\n18\n.*18 meshes")
# learn-projection -> ingest --projection -> recompute -> eval, and eval's note on a learned map.
add_test(NAME cli_learn_projection COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_learn_projection.sh $<TARGET_FILE:distinct_cli> ${scratch})
set_tests_properties(cli_learn_projection PROPERTIES PASS_REGULAR_EXPRESSION
  "512 -> 16 dimensions from [0-9]+ pairs of each kind, learned on the labels of 18 meshes.*dimension,trained\n16,18\nown map:\nnote: the descriptors are mapped by learned projection [0-9a-f]+, learned on the labels of 18 of these 18 queries.*distinction  1  strict.*other database's map:\nnote: the descriptors are mapped by learned projection [0-9a-f]+, learned on 18 meshes, none of them among these 18 queries\nplain store notes: 0")
add_test(NAME cli_generate_both COMMAND ${cli} generate mug ${scratch}/x.off --database ${scratch}/gen2)
set_tests_properties(cli_generate_both PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli_generate_torus COMMAND ${cli} generate torus ${scratch}/torus.off)
set_tests_properties(cli_generate_torus PROPERTIES FIXTURES_SETUP torus)
add_test(NAME cli_ingest_remembers COMMAND ${cli} ingest ${scratch}/cli.db ${scratch}/torus.off)
set_tests_properties(cli_ingest_remembers PROPERTIES FIXTURES_REQUIRED "clidb_mug;torus" FIXTURES_SETUP clidb_torus
  DEPENDS "cli_status;cli_status_json;cli_ls_json;cli_classes" PASS_REGULAR_EXPRESSION "1 added")
add_test(NAME cli_ingest_remembers_sets COMMAND ${cli} sql ${scratch}/cli.db
  "SELECT count(*) AS sets, max(points) AS points FROM parameter_sets" -f csv)
set_tests_properties(cli_ingest_remembers_sets PROPERTIES FIXTURES_REQUIRED clidb_torus PASS_REGULAR_EXPRESSION "sets,points\n1,4\n")
add_test(NAME cli_sql_write_refused COMMAND ${cli} sql ${scratch}/cli.db "DELETE FROM meshes")
set_tests_properties(cli_sql_write_refused PROPERTIES FIXTURES_REQUIRED clidb_mug WILL_FAIL TRUE)
add_test(NAME cli_sql_not_db COMMAND ${cli} sql ${scratch}/broken.off "SELECT 1")
set_tests_properties(cli_sql_not_db PROPERTIES PASS_REGULAR_EXPRESSION "broken.off: not a distinct database")

distinct_bench(bench_distinction ${DISTINCT_BLAS_LIBRARY} Threads::Threads CBLAS)

distinct_bench(bench_read SQLite::SQLite3)

distinct_bench(bench_flann ${DISTINCT_BLAS_LIBRARY} ${DISTINCT_LZ4_LIBRARY} Threads::Threads CBLAS)

# The growth plot (docs/scale.md "Growth"), drawn by the CLI's plot renderer.
add_executable(plot_growth bench/plot_growth.cpp ${PROJECT_SOURCE_DIR}/cli/plot.cpp)
target_link_libraries(plot_growth PRIVATE distinct)
target_include_directories(plot_growth PRIVATE ${PROJECT_SOURCE_DIR}/cli)
distinct_target_flags(plot_growth)

# FLANN against faiss (docs/scale.md "Which index library"), each library called directly.
distinct_bench(bench_ann faiss OpenMP::OpenMP_CXX ${DISTINCT_BLAS_LIBRARY} ${DISTINCT_LZ4_LIBRARY} Threads::Threads CBLAS)

# The README's main job: the demo runs end to end and names every planted part.
add_test(NAME cli_demo COMMAND ${cli} demo ${scratch}/demo -n 32)
set_tests_properties(cli_demo PROPERTIES
  PASS_REGULAR_EXPRESSION "chair\n.*back \\*.*most distinctive part [^\n]*: back \\(the planted one\\).*hammer\n.*head \\*.*: head \\(the planted one\\).*mug\n.*handle \\*.*: handle \\(the planted one\\)"
  FAIL_REGULAR_EXPRESSION "NOT the planted one"
  FIXTURES_SETUP demodb)
# The installed example app reads the demo database the CLI built.
add_test(NAME consumer_on_demo COMMAND ${CMAKE_CURRENT_BINARY_DIR}/install_test/build/app ${scratch}/demo/demo.db mug_03
  ${scratch}/mug_03_distinction.csv)
set_tests_properties(consumer_on_demo PROPERTIES FIXTURES_REQUIRED "demodb;consumer_app"
  PASS_REGULAR_EXPRESSION "mug_03: 32 regions at scale 0.25.*wrote the vertex map of [0-9]+ vertices")
# --profile-budget that is not a size: a clear error, exit 2, before anything is opened.
add_test(NAME cli_recompute_bad_budget COMMAND sh -c "'${cli}' recompute '${scratch}/no-such.db' --profile-budget 4X; echo \"exit $?\"")
set_tests_properties(cli_recompute_bad_budget PROPERTIES
  PASS_REGULAR_EXPRESSION "--profile-budget '4X' is not a size .*exit 2")
# Approximate distinction on the demo database: indexes built, stored, then reused.
add_test(NAME cli_recompute_approx COMMAND ${cli} recompute ${scratch}/demo/demo.db --approx --neighbors 32 --checks 64 --json)
set_tests_properties(cli_recompute_approx PROPERTIES FIXTURES_REQUIRED demodb FIXTURES_SETUP demoapprox
  PASS_REGULAR_EXPRESSION "\"scores_were_fresh\":false.*\"ann_built\":4,\"ann_added\":0,\"ann_removed\":0")
# --approx --index ivfpq (faiss) on a snapshot of the demo database: built and stored, then
# reused at another search setting.
add_test(NAME cli_recompute_ivfpq COMMAND sh -c "rm -f '${scratch}/demo_ivfpq.db' && sqlite3 '${scratch}/demo/demo.db' \"VACUUM INTO '${scratch}/demo_ivfpq.db'\" && '${cli}' recompute '${scratch}/demo_ivfpq.db' --approx --index ivfpq --neighbors 32 && '${cli}' recompute '${scratch}/demo_ivfpq.db' --approx --index ivfpq --neighbors 32 --checks 8")
set_tests_properties(cli_recompute_ivfpq PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "approximate \\(32 neighbours, 16 checks\\): faiss indexes 4 built.*approximate \\(32 neighbours, 8 checks\\): faiss indexes 0 built")
add_test(NAME cli_recompute_approx_again COMMAND ${cli} recompute ${scratch}/demo/demo.db --approx --neighbors 32 --checks 128)
set_tests_properties(cli_recompute_approx_again PROPERTIES FIXTURES_REQUIRED demoapprox
  PASS_REGULAR_EXPRESSION "approximate \\(32 neighbours, 128 checks\\): FLANN indexes 0 built")
add_test(NAME cli_status_approx COMMAND ${cli} status ${scratch}/demo/demo.db)
set_tests_properties(cli_status_approx PROPERTIES FIXTURES_REQUIRED demoapprox DEPENDS cli_recompute_approx_again
  PASS_REGULAR_EXPRESSION "distinction \\(dcg, approx checks=128 kmeans branching=64 iterations=5 centres=kmeans\\+\\+, 32 neighbours\\).*: fresh")

# Retrieval on the demo database (exact distinction from `distinct demo`): the table, the
# files it writes, queries by name and by file, and bad input.
file(MAKE_DIRECTORY ${scratch}/evalout)
add_test(NAME cli_eval COMMAND ${cli} eval ${scratch}/demo/demo.db --k 1,3 --out ${scratch}/evalout --matrix ${scratch}/evalout/m --json)
set_tests_properties(cli_eval PROPERTIES FIXTURES_REQUIRED demodb FIXTURES_SETUP demoeval
  PASS_REGULAR_EXPRESSION "\\[\\{\"method\":\"distinction\",\"K\":1,\"protocol\":\"strict\",\"NN\":[0-9.]+,\"FT\":.*\"method\":\"oracle\",\"K\":1,\"protocol\":\"paper\"")
add_test(NAME cli_eval_table COMMAND ${cli} eval ${scratch}/demo/demo.db --k 1 --methods distinction,centroid --protocol paper)
set_tests_properties(cli_eval_table PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "method +K +protocol +NN +FT +ST +E +DCG.*\ndistinction +1 +paper.*\ncentroid +1 +paper.*oracle scale \\(Table II\\)")
add_test(NAME cli_eval_files COMMAND ${CMAKE_COMMAND} -E cat ${scratch}/evalout/pr.csv ${scratch}/evalout/m.names.txt)
set_tests_properties(cli_eval_files PROPERTIES FIXTURES_REQUIRED demoeval
  PASS_REGULAR_EXPRESSION "recall,distinction K=1 strict,.*\n0.05,.*\n1,.*mug_00")
add_test(NAME cli_eval_no_classification COMMAND ${cli} eval ${scratch}/demo/demo.db --classification nope)
set_tests_properties(cli_eval_no_classification PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "nope")
add_test(NAME cli_eval_no_classification_fails COMMAND ${cli} eval ${scratch}/demo/demo.db --classification nope)
set_tests_properties(cli_eval_no_classification_fails PROPERTIES FIXTURES_REQUIRED demodb WILL_FAIL TRUE)
add_test(NAME cli_eval_no_distinction COMMAND ${cli} eval ${scratch}/cli.db)
set_tests_properties(cli_eval_no_distinction PROPERTIES FIXTURES_REQUIRED clidb_torus
  PASS_REGULAR_EXPRESSION "no exact distinction of classification 'default': run `distinct recompute")
add_test(NAME cli_query_mesh COMMAND ${cli} query ${scratch}/demo/demo.db --mesh mug_03 --k 3 --top 5)
# A query stores its target set only when the write lock is free (never waited for), so it
# runs alone, after the approximate recomputes of the same file: beside an eval or a
# recompute of demo.db (-j2, slower under the sanitizers) it found the lock taken, stored no
# set and cli_status_target_set failed.
set_tests_properties(cli_query_mesh PROPERTIES FIXTURES_REQUIRED demodb RUN_SERIAL TRUE
  DEPENDS "cli_recompute_approx;cli_recompute_approx_again;cli_status_approx"
  PASS_REGULAR_EXPRESSION "mug_03: [0-9]+ meshes ranked by distinction K=3.*\n +1 +[a-z]+_[0-9]+ +[a-z]+ +[0-9.e-]+ +[0-9]+->[0-9]+ [0-9]+->[0-9]+ [0-9]+->[0-9]+")
# The query stored its target set; status lists it.
add_test(NAME cli_status_target_set COMMAND ${cli} status ${scratch}/demo/demo.db)
set_tests_properties(cli_status_target_set PROPERTIES FIXTURES_REQUIRED demodb DEPENDS cli_query_mesh
  PASS_REGULAR_EXPRESSION "query target set \\(distinction; all scales; spacing 0\\.3; regions 10; seed 1\\) for [a-z]+: [0-9]+ meshes, [0-9.]+ MB")
add_test(NAME cli_query_flann COMMAND ${cli} query ${scratch}/demo/demo.db --mesh mug_03 --k 3 --top 3 --search flann --neighbors 8 --checks 32)
set_tests_properties(cli_query_flann PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "mug_03: [0-9]+ meshes ranked by distinction K=3.*\n +1 +[a-z]+_[0-9]+ +[a-z]+ +[0-9.e-]+ +[0-9]+->[0-9]+ [0-9]+->[0-9]+ [0-9]+->[0-9]+")
add_test(NAME cli_eval_flann_strict COMMAND ${cli} eval ${scratch}/demo/demo.db --k 3 --search flann --methods distinction)
set_tests_properties(cli_eval_flann_strict PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "--protocol paper")
add_test(NAME cli_eval_flann_paper COMMAND ${cli} eval ${scratch}/demo/demo.db --k 3 --search flann --protocol paper --methods distinction,random)
set_tests_properties(cli_eval_flann_paper PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "distinction +3 +paper +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+")
add_test(NAME cli_export_ply COMMAND ${cli} export ${scratch}/demo/demo.db mug_03 --out ${scratch}/mug_03.ply)
set_tests_properties(cli_export_ply PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "wrote .*mug_03.ply: [0-9]+ vertices, distinction at scale 0.25 \\([^)]*fresh\\), coloured blue 0 to red 1")
add_test(NAME cli_export_csv COMMAND ${cli} export ${scratch}/demo/demo.db mug_03 --format csv --scale 1 --out ${scratch}/mug_03.csv)
set_tests_properties(cli_export_csv PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "wrote .*mug_03.csv: [0-9]+ vertices")
add_test(NAME cli_export_unknown_mesh COMMAND ${cli} export ${scratch}/demo/demo.db nope --out ${scratch}/nope.ply)
set_tests_properties(cli_export_unknown_mesh PROPERTIES FIXTURES_REQUIRED demodb WILL_FAIL TRUE)
add_test(NAME cli_export_no_map COMMAND ${cli} export ${scratch}/cli.db torus --out ${scratch}/torus.ply)
set_tests_properties(cli_export_no_map PROPERTIES FIXTURES_REQUIRED clidb_torus PASS_REGULAR_EXPRESSION "run `distinct recompute`")
add_test(NAME cli_render COMMAND ${cli} render ${scratch}/demo/demo.db mug_03 --out ${scratch}/mug_03.png --regions 5 --size 200x150
  --no-colour-bar)
set_tests_properties(cli_render PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "wrote .*mug_03.png: 200x150, [0-9]+ triangles in [0-9]+ ms, view -?[0-9]+,-?[0-9]+")
# The default colours: the classification's shared 5th-95th percentile range, drawn as a bar
# below the picture (the image grows by the bar's strip); unit and per-mesh ranges on request.
add_test(NAME cli_render_shared_range COMMAND ${cli} render ${scratch}/demo/demo.db mug_03 --out ${scratch}/mug_03_bar.png --size 200x150)
set_tests_properties(cli_render_shared_range PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "mug_03_bar.png: 200x1[6-9][0-9], .*colours shared: blue 0[.][0-9]+ to red [01][.][0-9]+")
add_test(NAME cli_render_unit_range COMMAND ${cli} render ${scratch}/demo/demo.db mug_03 --out ${scratch}/mug_03_unit.png --range unit)
set_tests_properties(cli_render_unit_range PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "colours unit: blue 0.000 to red 1.000")
add_test(NAME cli_render_bad_range COMMAND ${cli} render ${scratch}/demo/demo.db mug_03 --out ${scratch}/x.png --range wide)
set_tests_properties(cli_render_bad_range PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "--range: wide not in")
add_test(NAME cli_render_bad_size COMMAND ${cli} render ${scratch}/demo/demo.db mug_03 --out ${scratch}/x.png --size 12by3)
set_tests_properties(cli_render_bad_size PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "--size must be WxH")
add_test(NAME cli_render_unwritable COMMAND ${cli} render ${scratch}/demo/demo.db mug_03 --out ${scratch}/no/such/dir/x.png)
set_tests_properties(cli_render_unwritable PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "x.png: cannot write")
add_test(NAME cli_demo_gallery COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/gallery_check.sh ${scratch}/demo/gallery)
set_tests_properties(cli_demo_gallery PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "gallery-status: ok 144 images")
add_test(NAME cli_render_unknown_mesh COMMAND ${cli} render ${scratch}/demo/demo.db nope --out ${scratch}/x.png)
set_tests_properties(cli_render_unknown_mesh PROPERTIES FIXTURES_REQUIRED demodb WILL_FAIL TRUE)
add_test(NAME cli_icon COMMAND ${cli} icon ${scratch}/demo/demo.db hammer_02 --out ${scratch}/hammer_02_icon.png --size 64)
set_tests_properties(cli_icon PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "wrote .*hammer_02_icon.png: 64x64, its most distinctive region at scale 0.25 \\(distinction [01][.][0-9]+\\)")
add_test(NAME cli_icons COMMAND ${cli} icons ${scratch}/demo/demo.db --out ${scratch}/icons --size 48)
set_tests_properties(cli_icons PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "wrote 48 icons and .*contact_sheet.png \\(420x[0-9]+\\)")
add_test(NAME cli_icon_unknown_mesh COMMAND ${cli} icon ${scratch}/demo/demo.db nope --out ${scratch}/nope_icon.png)
set_tests_properties(cli_icon_unknown_mesh PROPERTIES FIXTURES_REQUIRED demodb WILL_FAIL TRUE)
add_test(NAME cli_simplify COMMAND ${cli} simplify ${scratch}/demo/demo.db mug_03 --faces 300 --out ${scratch}/mug_03_simple.ply)
set_tests_properties(cli_simplify PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "wrote .*mug_03_simple.ply: [0-9]+ -> (300|2[0-9][0-9]) triangles \\(distinction weights")
add_test(NAME cli_simplify_saliency COMMAND ${cli} simplify ${scratch}/demo/demo.db chair_01 --faces 40 --weight saliency --out ${scratch}/chair_01_simple.ply)
set_tests_properties(cli_simplify_saliency PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "wrote .*chair_01_simple.ply: [0-9]+ -> [0-9]+ triangles \\(saliency weights")
add_test(NAME cli_simplify_too_many COMMAND ${cli} simplify ${scratch}/demo/demo.db mug_03 --faces 999999 --out ${scratch}/x.ply)
set_tests_properties(cli_simplify_too_many PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "mug_03: target face count must be 1..[0-9]+")
add_test(NAME cli_simplify_no_map COMMAND ${cli} simplify ${scratch}/cli.db torus --faces 10 --out ${scratch}/x.ply)
set_tests_properties(cli_simplify_no_map PROPERTIES FIXTURES_REQUIRED clidb_torus PASS_REGULAR_EXPRESSION "run `distinct recompute`")
add_test(NAME cli_gallery COMMAND ${cli} gallery ${scratch}/demo/demo.db --out ${scratch}/gallery --size 96 --icon-size 48
  --eval ${scratch}/evalout)
set_tests_properties(cli_gallery PROPERTIES FIXTURES_REQUIRED "demodb;demoeval" FIXTURES_SETUP gallery
  PASS_REGULAR_EXPRESSION "wrote .*gallery/index.html: 48 meshes")
# The page in a real (headless) browser: every image must load, and a missing one must show.
add_test(NAME gallery_in_browser COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/gallery_check.sh ${scratch}/gallery)
set_tests_properties(gallery_in_browser PROPERTIES FIXTURES_REQUIRED gallery
  PASS_REGULAR_EXPRESSION "gallery-status: ok 145 images" FAIL_REGULAR_EXPRESSION "missing")
add_test(NAME gallery_in_browser_missing COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/gallery_check.sh ${scratch}/gallery --remove-one)
set_tests_properties(gallery_in_browser_missing PROPERTIES FIXTURES_REQUIRED gallery
  PASS_REGULAR_EXPRESSION "gallery-status: missing img/")
# The interactive viewer in headless Chromium over the DevTools protocol (tests/browser/viewer_check.py):
# no console error, the mesh on the canvas, another scale other colours, a click a region.
find_program(browser_python NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(browser_python)
# Names that one file-name stem would join (a<b, a>b, a_b, ...): a file per mesh everywhere.
  add_test(NAME gallery_colliding_names COMMAND ${browser_python} ${CMAKE_CURRENT_SOURCE_DIR}/cli/gallery_names.py ${cli}
    ${scratch}/gallery_names)
  set_tests_properties(gallery_colliding_names PROPERTIES PASS_REGULAR_EXPRESSION "gallery names: ok")
  add_test(NAME viewer_in_browser COMMAND ${browser_python} ${CMAKE_CURRENT_SOURCE_DIR}/browser/viewer_check.py ${scratch}/gallery mug_03
    --max-seconds 20)
  set_tests_properties(viewer_in_browser PROPERTIES FIXTURES_REQUIRED gallery PASS_REGULAR_EXPRESSION "viewer check: ok"
    RESOURCE_LOCK browser)
  # At 400 meshes the gallery page and the viewer open in under 3 s (not under the sanitizers,
  # whose CLI is several times slower at building the gallery: the timing is the browser's).
  if(NOT DISTINCT_SANITIZE)
    add_test(NAME gallery_400_setup COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/gallery_400.sh $<TARGET_FILE:distinct_cli>
      ${scratch}/g400)
    set_tests_properties(gallery_400_setup PROPERTIES FIXTURES_SETUP g400 TIMEOUT 900
      PASS_REGULAR_EXPRESSION "index.html: 402 meshes; viewer/index.html: 402 meshes")
    add_test(NAME viewer_400_meshes COMMAND ${browser_python} ${CMAKE_CURRENT_SOURCE_DIR}/browser/viewer_check.py ${scratch}/g400/gallery
      mug_03 --max-seconds 3)
    # Alone: beside the suite's other tests (-j2 on two cores) the browser took 5.3 s twice.
    set_tests_properties(viewer_400_meshes PROPERTIES FIXTURES_REQUIRED g400 PASS_REGULAR_EXPRESSION "viewer check: ok"
      RESOURCE_LOCK browser RUN_SERIAL TRUE)
  endif()
endif()
# The SQL functions' loadable extension in the stock sqlite3 shell and Python's sqlite3
# (docs/sql-functions.md): the same answers as distinct sql and distinct query.
if(NOT DISTINCT_SANITIZE)  # the shell and Python are not instrumented: an ASan library cannot load into them
add_test(NAME sql_extension_shell COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/sql_extension_check.sh $<TARGET_FILE:distinct_cli>
  $<TARGET_FILE:distinct_sqlite> ${scratch}/demo/demo.db ${browser_python})
set_tests_properties(sql_extension_shell PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "extension check: ok")
endif()
add_test(NAME cli_gallery_no_eval COMMAND ${cli} gallery ${scratch}/demo/demo.db --out ${scratch}/gallery2 --eval ${scratch}/nowhere)
set_tests_properties(cli_gallery_no_eval PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "pr.png: not found")
add_test(NAME cli_query_file_json COMMAND ${cli} query ${scratch}/demo/demo.db ${scratch}/mug.off --k 1 --top 2 --json)
set_tests_properties(cli_query_file_json PROPERTIES FIXTURES_REQUIRED "demodb;mug"
  PASS_REGULAR_EXPRESSION "\"results\":\\[\\{\"rank\":1,\"mesh\":\"[a-z_0-9]+\",\"class\":\"[a-z]+\",\"cost\":[0-9.e-]+,\"pairs\":\\[\\{\"query_point\"")
add_test(NAME cli_query_unreadable COMMAND ${cli} query ${scratch}/demo/demo.db ${scratch}/broken.off)
set_tests_properties(cli_query_unreadable PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "broken.off: line 4")
add_test(NAME cli_query_unreadable_fails COMMAND ${cli} query ${scratch}/demo/demo.db ${scratch}/broken.off)
set_tests_properties(cli_query_unreadable_fails PROPERTIES FIXTURES_REQUIRED demodb WILL_FAIL TRUE)
add_test(NAME cli_query_k_too_large COMMAND ${cli} query ${scratch}/demo/demo.db --mesh mug_03 --k 12 --regions 10 --plain)
set_tests_properties(cli_query_k_too_large PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "--k 12 is larger than the 10 regions selected per mesh")
add_test(NAME cli_query_k_too_large_fails COMMAND ${cli} query ${scratch}/demo/demo.db --mesh mug_03 --k 12 --regions 10 --plain)
set_tests_properties(cli_query_k_too_large_fails PROPERTIES FIXTURES_REQUIRED demodb WILL_FAIL TRUE)
# The default's fallback matches targets with fewer regions than K (as many pairs as they have).
add_test(NAME cli_query_budget_below_k COMMAND ${cli} query ${scratch}/demo/demo.db --mesh mug_03 --k 3 --regions 1 --top 1)
set_tests_properties(cli_query_budget_below_k PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "1  (mug|cup)_")

distinct_bench(bench_query SQLite::SQLite3)

distinct_bench(bench_render SQLite::SQLite3)

distinct_bench(bench_simplify SQLite::SQLite3)

# Hardening of the command line (issue 12): exit codes, failed writes, read-only WAL access,
# UTF-8 JSON, option ranges, concurrent writers. One ctest test per case of the script.
foreach(case usage_exit_2 full_output partial_files readonly_wal utf8_json bad_options remove_twice two_ingests
    wait_for_writer)
  add_test(NAME hardening_cli_${case}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/hardening_cli.sh ${case} ${cli} ${CMAKE_CURRENT_BINARY_DIR}/hardening_cli)
  set_tests_properties(hardening_cli_${case} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()
# The command line's edges of issue 38 (tests/cli/edges_cli.sh): a dropped table, blob sizes,
# stale scores drawn on request, simplification targets, relabel's classification.
foreach(case missing_table status_deep allow_stale simplify_target relabel_only)
  add_test(NAME edges_cli_${case}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/edges_cli.sh ${case} ${cli} ${CMAKE_CURRENT_BINARY_DIR}/edges_cli)
  set_tests_properties(edges_cli_${case} PROPERTIES PASS_REGULAR_EXPRESSION "ok: ${case}" TIMEOUT 300)
endforeach()
# The retrieval surface of issue 39 (tests/cli/surface_cli.sh): short help, research settings apart,
# removed options saying where they went, bad values naming their option.
foreach(case help removed bad_values)
  add_test(NAME surface_cli_${case}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/surface_cli.sh ${case} ${cli} ${CMAKE_CURRENT_BINARY_DIR}/surface_cli)
  set_tests_properties(surface_cli_${case} PROPERTIES PASS_REGULAR_EXPRESSION "ok: ${case}" TIMEOUT 120)
endforeach()
add_subdirectory(fuzz)
add_subdirectory(layering)

# A ';' in a doctest name splits it into two ctest tests that match nothing and pass (CMake's
# list separator): no test name may hold one.
add_test(NAME test_names_without_semicolons
  COMMAND sh -c "! grep -n 'TEST_CASE(\"[^\"]*;' ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")

# Smoke runs of every other program in tests/bench/ (issue 22): each documented command runs on
# the built-in database, so a later change cannot break it silently; errors are messages.
set(bench_demo ${scratch}/demo)
# The scripts that copy a database copy a snapshot of the demo's (taken by SQLite's backup, so
# consistent while other tests write to the original), never the live file.
add_test(NAME bench_demo_snapshot COMMAND sh -c "mkdir -p '${scratch}/bench' && rm -f '${scratch}/bench/demo.db' && sqlite3 '${bench_demo}/demo.db' \".backup '${scratch}/bench/demo.db'\"")
set_tests_properties(bench_demo_snapshot PROPERTIES FIXTURES_REQUIRED demodb FIXTURES_SETUP benchdb)
add_test(NAME bench_describe_smoke COMMAND bench_describe ${bench_demo}/meshes --limit 3 --points 8)
set_tests_properties(bench_describe_smoke PROPERTIES PASS_REGULAR_EXPRESSION "per mesh throughput")
add_test(NAME bench_describe_bad_dir COMMAND bench_describe ${scratch}/no-such-dir)
set_tests_properties(bench_describe_bad_dir PROPERTIES WILL_FAIL TRUE)
add_test(NAME bench_describe_bad_dir_message COMMAND bench_describe ${scratch}/no-such-dir)
set_tests_properties(bench_describe_bad_dir_message PROPERTIES PASS_REGULAR_EXPRESSION "bench_describe: error: .*no-such-dir")
add_test(NAME bench_distinction_smoke COMMAND bench_distinction --store ${scratch}/bench/demo.db --kernel-scales 1)
add_test(NAME bench_flann_smoke COMMAND bench_flann ${bench_demo}/demo.db 20 16 0)
add_test(NAME bench_ann_smoke COMMAND bench_ann ${bench_demo}/demo.db demo 40 16 0 flann,HNSW)
set_tests_properties(bench_ann_smoke PROPERTIES FIXTURES_REQUIRED demodb ENVIRONMENT "OMP_WAIT_POLICY=passive"
  PASS_REGULAR_EXPRESSION "faiss HNSW32 [^\n]* [01][.][0-9]+ +[0-9.]+ +-?[01][.][0-9]+")
add_test(NAME bench_read_smoke COMMAND bench_read ${bench_demo}/demo.db 1)
add_test(NAME bench_render_smoke COMMAND bench_render ${bench_demo}/demo.db mug_03 --runs 1)
add_test(NAME bench_simplify_smoke COMMAND bench_simplify ${bench_demo}/demo.db --count 2 --samples 2000 --no-speed)
add_test(NAME bench_simplify_bad_samples COMMAND bench_simplify ${bench_demo}/demo.db --samples 20000 --no-speed)
add_test(NAME centroid_retrieval_smoke COMMAND centroid_retrieval ${bench_demo}/meshes ${bench_demo}/classes.txt)
add_test(NAME bench_approx_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_approx.sh ${PROJECT_BINARY_DIR}
  ${scratch}/bench/demo.db demo)
add_test(NAME bench_incremental_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_incremental.sh ${PROJECT_BINARY_DIR}
  ${scratch}/bench/demo.db ${bench_demo}/meshes)
add_test(NAME make_princeton_size_store_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/smoke_make_store.sh
  ${PROJECT_BINARY_DIR} ${scratch}/bench/demo.db ${CMAKE_CURRENT_BINARY_DIR}/make_store_smoke)
set_tests_properties(bench_distinction_smoke bench_approx_smoke bench_incremental_smoke make_princeton_size_store_smoke
  PROPERTIES FIXTURES_REQUIRED "demodb;benchdb")
set_tests_properties(bench_describe_bad_dir bench_describe_bad_dir_message bench_flann_smoke
  bench_read_smoke bench_render_smoke bench_simplify_smoke bench_simplify_bad_samples centroid_retrieval_smoke
  PROPERTIES FIXTURES_REQUIRED demodb)
set_tests_properties(bench_describe_smoke PROPERTIES FIXTURES_REQUIRED demodb)
set_tests_properties(bench_distinction_smoke PROPERTIES PASS_REGULAR_EXPRESSION "ratio store / kernel")
set_tests_properties(bench_flann_smoke PROPERTIES PASS_REGULAR_EXPRESSION "checks|recall")
set_tests_properties(bench_read_smoke PROPERTIES PASS_REGULAR_EXPRESSION "vertex_map .* ms per mesh")
set_tests_properties(bench_render_smoke PROPERTIES PASS_REGULAR_EXPRESSION "mug_03, [0-9]+ triangles, 512x512: render median")
set_tests_properties(bench_simplify_smoke PROPERTIES PASS_REGULAR_EXPRESSION "inside mean below plain Garland-Heckbert's on [0-9]+ of 2")
set_tests_properties(bench_simplify_bad_samples PROPERTIES PASS_REGULAR_EXPRESSION "--samples must be 1 to 16384")
set_tests_properties(centroid_retrieval_smoke PROPERTIES PASS_REGULAR_EXPRESSION "NN [0-9.]+ +FT")
set_tests_properties(bench_approx_smoke PROPERTIES PASS_REGULAR_EXPRESSION "approx checks=")
set_tests_properties(bench_incremental_smoke PROPERTIES ENVIRONMENT "CLA=demo;MESH=mug_07;MESH_CLASS=mug;RELABEL=cup_00;RELABEL_CLASS=mug"
  PASS_REGULAR_EXPRESSION "relabel 1 mesh .*nothing changed")
set_tests_properties(make_princeton_size_store_smoke PROPERTIES PASS_REGULAR_EXPRESSION "combined +psb_")

# Smoke runs of the query benchmark the README names (the default settings and --plain).
add_test(NAME bench_query_smoke COMMAND bench_query ${scratch}/demo/demo.db --queries 2)
set_tests_properties(bench_query_smoke PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "whole call")
add_test(NAME bench_query_smoke_plain COMMAND bench_query ${scratch}/demo/demo.db --queries 2 --plain)
set_tests_properties(bench_query_smoke_plain PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "whole call")

# The default of eval, its paired comparisons and seeds, and query --plain.
add_test(NAME cli_eval_paired COMMAND ${cli} eval ${scratch}/demo/demo.db --k 3 --methods distinction,random --protocol strict
  --seeds 2 --against-plain)
set_tests_properties(cli_eval_paired PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "random \\(2 seeds\\).*distinction \\(--plain\\).*distinction - distinction --plain K=3 strict.*distinction - random K=3 strict")
# The research surface's budget study (research/README.md): a row per budget and method, the
# paired differences, budget.csv and budget.png; without --out it is refused.
add_test(NAME cli_eval_budgets COMMAND ${cli} eval ${scratch}/demo/demo.db --k 3 --methods distinction,random --protocol strict
  --budgets 1,0 --out ${scratch}/budgets)
set_tests_properties(cli_eval_budgets PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "1  distinction .*1  random .*all  random  +3  strict  +[0-9.]+  +[0-9.]+  [+-][0-9.]+ \\[")
add_test(NAME cli_eval_budgets_need_out COMMAND ${cli} eval ${scratch}/demo/demo.db --budgets 1,0)
set_tests_properties(cli_eval_budgets_need_out PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "--budgets needs --out DIR")
add_test(NAME cli_eval_reverse COMMAND ${cli} eval ${scratch}/demo/demo.db --k 3 --methods distinction,random --protocol strict
  --reverse-weight 0.5)
set_tests_properties(cli_eval_reverse PROPERTIES FIXTURES_REQUIRED demodb
  PASS_REGULAR_EXPRESSION "distinction +3 +strict.*random +3 +strict.*distinction - random K=3 strict")
add_test(NAME cli_query_plain COMMAND ${cli} query ${scratch}/demo/demo.db --mesh chair_00 --plain --top 1)
set_tests_properties(cli_query_plain PROPERTIES FIXTURES_REQUIRED demodb PASS_REGULAR_EXPRESSION "1  chair_")

# distinct-mpi with 2 ranks (docs/mpi.md "Recompute over MPI"): bit-identical to one process, from
# scratch and incrementally; a kill during a 2-rank run loses only uncommitted chunks.
if(TARGET distinct_mpi)
  set(mpi_work ${CMAKE_CURRENT_BINARY_DIR}/mpi_test)
  set(mpi_args $<TARGET_FILE:distinct_cli> $<TARGET_FILE:distinct_mpi> ${MPIEXEC_EXECUTABLE} ${mpi_work})
  add_test(NAME mpi_setup COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_test.sh setup ${mpi_args}
    ${scratch}/demo/meshes ${scratch}/demo/classes.txt)
  set_tests_properties(mpi_setup PROPERTIES FIXTURES_REQUIRED demodb FIXTURES_SETUP mpidb TIMEOUT 600)
  add_test(NAME mpi_identical COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_test.sh identical ${mpi_args})
  add_test(NAME mpi_kill COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_test.sh kill ${mpi_args})
  add_test(NAME mpi_free COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_test.sh free ${mpi_args})
  add_test(NAME approx_reproducible COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_test.sh approx ${mpi_args})
  add_test(NAME approx_reproducible_ivfpq COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_test.sh approx ${mpi_args} ivfpq)
  # Not at once: each runs 2 ranks on this machine's 2 cores. OpenMPI's own allocations are
  # not ours to free: no leak report for it under the sanitizers.
  # The README's MPI benchmark, on the same small database.
  add_test(NAME bench_mpi_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_mpi.sh ${PROJECT_BINARY_DIR}
    ${mpi_work}/base.db demo 2)
  set_tests_properties(approx_reproducible approx_reproducible_ivfpq PROPERTIES
    PASS_REGULAR_EXPRESSION "approx1 and approx_ranks: the same scores.*remove, approx with 2 ranks: the same")
  set_tests_properties(mpi_identical mpi_kill mpi_free approx_reproducible approx_reproducible_ivfpq bench_mpi_smoke PROPERTIES FIXTURES_REQUIRED mpidb RESOURCE_LOCK mpi
    TIMEOUT 900 ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0;MPIEXEC=${MPIEXEC_EXECUTABLE}")
  set_tests_properties(bench_mpi_smoke PROPERTIES PASS_REGULAR_EXPRESSION "2 ranks.*identical to the single process")
  # The README's crossover benchmark (exact against --approx by size), on the same database.
  add_test(NAME bench_crossover_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_crossover.sh ${PROJECT_BINARY_DIR}
    ${mpi_work}/base.db demo 24)
  set_tests_properties(bench_crossover_smoke PROPERTIES FIXTURES_REQUIRED mpidb PASS_REGULAR_EXPRESSION
    "\n +24 [|] +[0-9.]+ +[0-9]+ [|] +[0-9.]+ +[0-9]+ [|] +[0-9]+ [|] [01][.][0-9]+ / ")
  # The growth curve's benchmark (docs/scale.md "Growth") on the 24 test meshes: two sizes, every mode.
  add_test(NAME bench_growth_smoke COMMAND bash -c
    "awk 'NR == FNR {c[$1] = $2; next} {n = $0; sub(\".*/\", \"\", n); sub(\"[.]off$\", \"\", n); print $0, c[n]}' \
       $1/classes.txt <(ls $1/meshes/*.off) > $2/growth_order.txt && \
     bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_growth.sh ${PROJECT_BINARY_DIR} $2/growth_order.txt $2/growth 12 24"
    _ ${CMAKE_CURRENT_BINARY_DIR}/mpi_test ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(bench_growth_smoke PROPERTIES FIXTURES_REQUIRED mpidb PASS_REGULAR_EXPRESSION
    "[|] 24 [|] without [|] [0-9.]+ [|] [0-9]+ [|] [0-9]+ [|] [0-9]+ [|]")
  add_test(NAME plot_growth_smoke COMMAND sh -c "$<TARGET_FILE:plot_growth> '${CMAKE_CURRENT_BINARY_DIR}/growth/table.md' '${CMAKE_CURRENT_BINARY_DIR}/growth/growth.png' && test -s '${CMAKE_CURRENT_BINARY_DIR}/growth/growth.png'")
  set_tests_properties(plot_growth_smoke PROPERTIES DEPENDS bench_growth_smoke FIXTURES_REQUIRED mpidb)
endif()

# The Python module (tests/python, pytest from Debian's python3-pytest): values equal the C++
# read API's, SQL's and the CLI's; every bad input is an exception.
if(DISTINCT_HAVE_PYTHON)
  # Under the sanitizers the interpreter is not instrumented: ASan's runtime is preloaded so
  # that the module can load, with libstdc++ (the interpreter does not link it, and ASan's
  # __cxa_throw interceptor finds no real one otherwise: a CHECK failure at the first C++
  # throw), and leaks are not reported (the interpreter's own are not ours).
  set(python_sanitizer_env "")
  if(DISTINCT_SANITIZE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan_runtime
      OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so OUTPUT_VARIABLE cxx_runtime
      OUTPUT_STRIP_TRAILING_WHITESPACE)
    set(python_sanitizer_env "LD_PRELOAD=${asan_runtime}:${cxx_runtime};ASAN_OPTIONS=detect_leaks=0")
  endif()
  add_test(NAME python_tests COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_tests PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;DISTINCT_CLI=$<TARGET_FILE:distinct_cli>;${python_sanitizer_env}"
    PASS_REGULAR_EXPRESSION "[0-9]+ passed" FAIL_REGULAR_EXPRESSION "[0-9]+ (failed|error)")
  # The README's example on the demo database: each class's best region, a coloured PLY that
  # the library reads back.
  add_test(NAME python_example COMMAND sh -c "'${Python_EXECUTABLE}' '${PROJECT_SOURCE_DIR}/examples/distinctive_regions.py' '${scratch}/demo/demo.db' mug_03 '${scratch}/mug_03_distinction.ply' && '$<TARGET_FILE:distinct_cli>' describe '${scratch}/mug_03_distinction.ply' -n 1 -s 1 -f json | head -c 20")
  set_tests_properties(python_example PROPERTIES FIXTURES_REQUIRED demodb ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;${python_sanitizer_env}"
    PASS_REGULAR_EXPRESSION "chair +chair_[0-9]+ +region +[0-9]+ +distinction [01][.][0-9]+.*mug +mug_.*wrote .*mug_03_distinction.ply.*\\{\"mesh\"")
  # The README's Python benchmark, on the demo database.
  add_test(NAME bench_python_smoke COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_python.py ${PROJECT_BINARY_DIR}
    ${scratch}/demo/demo.db 1)
  set_tests_properties(bench_python_smoke PROPERTIES FIXTURES_REQUIRED demodb ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;${python_sanitizer_env}"
    PASS_REGULAR_EXPRESSION "0.25 +1536 .*x\n.*region_scores +[0-9.]+ ms per call from Python.*vertex_map")
endif()

# The README and docs/ (issue 21): every relative link and image resolves, every command of
# the README's tour is a real subcommand with real options (and every subcommand is shown),
# and docs/commands.md names only real options. Debian's interpreter, standard library only.
if(DEFINED Python_EXECUTABLE)
  set(docs_python ${Python_EXECUTABLE})
else()
  find_program(docs_python NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT docs_python)
    find_program(docs_python NAMES python3)
  endif()
endif()
if(docs_python)
  set(docs_mpi "")
  if(TARGET distinct_mpi)
    set(docs_mpi $<TARGET_FILE:distinct_mpi>)
  endif()
  add_test(NAME docs_links_and_tour COMMAND ${docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/cli/docs_check.py ${PROJECT_SOURCE_DIR}
    $<TARGET_FILE:distinct_cli> ${docs_mpi})
  # distinct-mpi --help under the sanitizers: OpenMPI's own allocations are not ours to free.
  set_tests_properties(docs_links_and_tour PROPERTIES PASS_REGULAR_EXPRESSION "pages checked, 0 problems"
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
  # The tour run as written, from the README's own text, in an empty directory (36 s here; not
  # under the sanitizers, where each of its commands is run by the tests above).
  if(NOT DISTINCT_SANITIZE)
    set(tour_mpi "")
    if(TARGET distinct_mpi)
      set(tour_mpi $<TARGET_FILE:distinct_mpi> ${MPIEXEC_EXECUTABLE})
    endif()
    set(tour_python "")
    if(DISTINCT_HAVE_PYTHON)
      set(tour_python --python ${Python_EXECUTABLE} ${PROJECT_BINARY_DIR}/python)
    endif()
    add_test(NAME readme_tour_runs COMMAND ${docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/cli/tour_check.py ${PROJECT_SOURCE_DIR}/README.md
      $<TARGET_FILE:distinct_cli> ${CMAKE_CURRENT_BINARY_DIR}/tour ${tour_mpi} ${tour_python})
    set_tests_properties(readme_tour_runs PROPERTIES PASS_REGULAR_EXPRESSION "tour: ok" TIMEOUT 900 RESOURCE_LOCK mpi)
  endif()
else()
  message(WARNING "no python3: the docs check (docs_links_and_tour) is not registered")
endif()

# The fast set (`ctest -LE slow`, about a minute on two cores): everything but the tests that
# build or load a large store, run the whole README tour, a browser on 400 meshes, the real
# data, kills, the install round trip, the layering probes' builds and the Python suite.
foreach(slow gallery_400_setup viewer_400_meshes readme_tour_runs realdata python_tests python_threads kill_ingest
             install_consumer consumer_on_demo layering_refuses_forbidden_include hardening_cli_wait_for_writer)
  if(TEST ${slow})
    set_property(TEST ${slow} APPEND PROPERTY LABELS slow)
  endif()
endforeach()
# Left out of the sanitizer pass (.ci/run; each runs in release): the kill test (the file's
# state after SIGKILL, ~5 minutes under ASan over ingest code the core tests cover), the
# build's own checks (the install round trip and the layering probes compile; they run little
# of ours), and three whole-command runs of ~100-130 s each under ASan whose code the unit
# tests run there (ann_ivfpq_test, projection_test).
foreach(t kill_ingest install_consumer consumer_on_demo layering_refuses_forbidden_include approx_reproducible_ivfpq
          cli_recompute_ivfpq cli_learn_projection)
  if(TEST ${t})
    set_property(TEST ${t} APPEND PROPERTY LABELS nosan)
  endif()
endforeach()
