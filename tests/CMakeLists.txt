# Tests mirror the source tree: tests/engine/scene/stability_test.cpp tests engine/scene/stability.
find_package(GTest REQUIRED)
find_package(SQLite3 REQUIRED)
include(GoogleTest)

function(segscale_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  # Tests run two at a time on two cores: waiting threads must sleep, not spin (core/team.h).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
endfunction()

segscale_test(linear_oscillator_test engine/dem/contact/linear_oscillator_test.cpp segscale_engine)
segscale_test(dem_scene_test engine/scene/dem_scene_test.cpp segscale_engine)
segscale_test(continuum_scene_test engine/scene/continuum_scene_test.cpp segscale_engine)
segscale_test(presets_test engine/scene/presets_test.cpp segscale_engine)
segscale_test(stability_test engine/scene/stability_test.cpp segscale_engine)
segscale_test(scene_json_test api/json/scene_json_test.cpp segscale_api)
segscale_test(campaign_test api/json/campaign_test.cpp segscale_api)
segscale_test(commands_test api/cli/commands_test.cpp segscale_api)
segscale_test(report_test api/cli/report_test.cpp segscale_api)

# The real binary, as a user types it: exit codes are part of the public contract.
function(segscale_cli_test name expected_rc)
  add_test(NAME cli.${name}
    COMMAND ${CMAKE_COMMAND} -DEXPECTED=${expected_rc} -DCMD=$<TARGET_FILE:segscale> "-DARGS=${ARGN}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/support/expect_exit.cmake)
  set_tests_properties(cli.${name} PROPERTIES LABELS cli)
endfunction()
segscale_cli_test(check_S1_paper_unstable 3 check --preset S1 --scale paper)
segscale_cli_test(check_L2_paper_runnable 0 check --preset L2 --scale paper)
segscale_cli_test(check_unknown_preset 2 check --preset X9)
segscale_cli_test(check_bad_flag 2 check --no-such-flag)
segscale_cli_test(presets 0 presets)

segscale_test(team_test engine/core/team_test.cpp segscale_engine)
segscale_test(line_aligned_test engine/core/line_aligned_test.cpp segscale_engine)
segscale_test(geometry_test engine/dem/geometry_test.cpp segscale_engine)
segscale_test(system_test engine/dem/system_test.cpp segscale_engine)
segscale_test(shear_cell_test engine/dem/shear_cell_test.cpp segscale_engine)

# Benchmarks: built with the project into the build folder, run by hand or by
# tests/bench/*.sh, never by ctest.
function(segscale_bench name)
  add_executable(${name} bench/${name}.cpp)
  target_link_libraries(${name} PRIVATE segscale_engine)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endfunction()
segscale_bench(dem_bench)
target_link_libraries(dem_bench PRIVATE segscale_storage)  # --prepared keeps the prepared cell
add_test(NAME bench.dem_bench_prepared
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/dem_bench_prepared_test.sh $<TARGET_FILE:dem_bench>)
set_tests_properties(bench.dem_bench_prepared PROPERTIES LABELS cli TIMEOUT 300
  ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
segscale_bench(continuum_bench)
segscale_bench(dem_error_bench)
segscale_bench(team_bench)
segscale_bench(two_core_bench)
find_package(OpenMP)  # only for team_bench's comparison; the engine does not use it
if(OpenMP_CXX_FOUND)
  target_link_libraries(team_bench PRIVATE OpenMP::OpenMP_CXX)
endif()
# A benchmark refuses a bad argument by name (exit 2, `refusal` on stderr), and a short run
# prints every section (`sections` on stdout): bench.<name>_refuses_<what>, bench.<name>_short.
function(segscale_bench_cli_tests name what bad_args refusal short_args sections)
  add_test(NAME bench.${name}_refuses_${what}
    COMMAND ${CMAKE_COMMAND} -DEXPECTED=2 -DCMD=$<TARGET_FILE:${name}> "-DARGS=${bad_args}"
            "-DSTDERR_REGEX=${refusal}" -P ${CMAKE_CURRENT_SOURCE_DIR}/support/expect_exit.cmake)
  add_test(NAME bench.${name}_short
    COMMAND ${CMAKE_COMMAND} -DEXPECTED=0 -DCMD=$<TARGET_FILE:${name}> "-DARGS=${short_args}"
            "-DSTDOUT_REGEX=${sections}" -P ${CMAKE_CURRENT_SOURCE_DIR}/support/expect_exit.cmake)
  set_tests_properties(bench.${name}_refuses_${what} bench.${name}_short PROPERTIES
    LABELS cli TIMEOUT 120)
endfunction()
segscale_bench_cli_tests(team_bench bad_work "--work-us;0" "--work-us 0: a number from 1 to 100000"
  "--jobs;100;--work-us;20;--chunks;20;--rounds;1"
  "core::Team, 2 members:.*(median: two threads joined after every job [0-9.]+x one thread, with no join [0-9.]+x|fixed jobs: not run)")
segscale_bench_cli_tests(two_core_bench bad_passes "--passes;0"
  "--passes 0: a whole number from 1 to 1000000" "--particles;512;--passes;20;--exported;64"
  "(in turn on CPU 0: +range 0 +[0-9.]+ +range 1 +[0-9.]+.*CPUs 0 and 1 together: +range 0 +[0-9.]+|not run: needs 2 CPUs)")

# segscale run end to end on a short L2 quick job, and a refusal with the stability reason.
add_test(NAME cli.run_L2_quick_short
  COMMAND ${CMAKE_COMMAND} -DEXPECTED=0 -DCMD=$<TARGET_FILE:segscale>
          "-DARGS=run;${CMAKE_CURRENT_SOURCE_DIR}/support/scenes/l2_quick_short.json;--out;${CMAKE_CURRENT_BINARY_DIR}/run_l2_short"
          "-DEXPECT_FILES=${CMAKE_CURRENT_BINARY_DIR}/run_l2_short/summary.json;${CMAKE_CURRENT_BINARY_DIR}/run_l2_short/raw.json"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/support/expect_exit.cmake)
set_tests_properties(cli.run_L2_quick_short PROPERTIES LABELS cli)
segscale_cli_test(run_S1_paper_refused 3 run --preset S1 --scale paper --out ${CMAKE_CURRENT_BINARY_DIR}/run_s1)
# The paper's S1 with its intruder sub-stepped passes at the paper's dt; a short quick S1 runs
# sub-stepped end to end and says so in its summary.
add_test(NAME cli.check_S1_paper_substeps
  COMMAND ${CMAKE_COMMAND} -DEXPECTED=0 -DCMD=$<TARGET_FILE:segscale>
          "-DARGS=check;${CMAKE_CURRENT_SOURCE_DIR}/support/scenes/s1_paper_substeps.json"
          "-DSTDOUT_REGEX=\"intruder_substeps\": 2,"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/support/expect_exit.cmake)
add_test(NAME cli.run_S1_quick_substeps_short
  COMMAND ${CMAKE_COMMAND} -DEXPECTED=0 -DCMD=$<TARGET_FILE:segscale>
          "-DARGS=run;${CMAKE_CURRENT_SOURCE_DIR}/support/scenes/s1_quick_substeps_short.json;--out;${CMAKE_CURRENT_BINARY_DIR}/run_s1_sub"
          "-DMATCH_FILE=${CMAKE_CURRENT_BINARY_DIR}/run_s1_sub/summary.json"
          "-DMATCH_REGEX=\"intruder_substeps\": [2-9]"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/support/expect_exit.cmake)
set_tests_properties(cli.check_S1_paper_substeps cli.run_S1_quick_substeps_short PROPERTIES
  LABELS cli)
segscale_test(scaling_fit_test engine/analysis/scaling_fit_test.cpp segscale_engine)
segscale_test(profiles_test engine/analysis/profiles_test.cpp segscale_engine)
segscale_test(dem_job_test server/jobs/dem_job_test.cpp segscale_api)
segscale_test(queue_test server/queue_test.cpp segscale_server)
segscale_test(segregation_model_test engine/continuum/segregation_model_test.cpp segscale_engine)
segscale_test(background_fit_test engine/analysis/background_fit_test.cpp segscale_engine)
segscale_test(catalog_test storage/catalog_test.cpp segscale_storage SQLite::SQLite3)
segscale_test(h5_document_test storage/h5_document_test.cpp segscale_storage)
segscale_test(snapshot_file_test storage/snapshot_file_test.cpp segscale_storage)
segscale_test(result_h5_test api/json/result_h5_test.cpp segscale_api)

# The engine picks its widest vector code when it runs (AVX-512, AVX2 or the baseline), so the
# same binary must run on a CPU without AVX-512: the pair loop's tests under valgrind, whose
# emulated CPU reports AVX2 but no AVX-512. A build that ran an AVX-512 instruction without
# asking the CPU ends there with SIGILL (1ef50f5's did). Not in the sanitizer builds, which
# valgrind cannot run.
find_program(VALGRIND valgrind)
if(VALGRIND AND NOT SEGSCALE_SANITIZE AND NOT SEGSCALE_TSAN)
  add_test(NAME engine.runs_without_avx512
           COMMAND ${VALGRIND} -q --error-exitcode=99 $<TARGET_FILE:system_test>
                   --gtest_filter=PairLoop.BatchedForcesAreTheSumOfEveryPairAlone:Determinism.WideDistanceTestsGiveTheBitsOfTheScalarOne)
  set_tests_properties(engine.runs_without_avx512 PROPERTIES LABELS unit TIMEOUT 300
                       ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
endif()

# The daemon end to end over loopback (real process, kill -9 and restart included).
add_test(NAME daemon.e2e COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/api/http/daemon_e2e.sh $<TARGET_FILE:segscale>)
set_tests_properties(daemon.e2e PROPERTIES LABELS e2e TIMEOUT 900 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

# The container image's and systemd unit's steps, without Docker or systemd (deploy/).
add_test(NAME deploy.image_steps
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/image_steps_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(deploy.image_steps PROPERTIES LABELS e2e TIMEOUT 120)
