find_package(Catch2 2 REQUIRED)
include(Catch)

add_library(taut_test_main OBJECT main.cpp)
target_link_libraries(taut_test_main PUBLIC Catch2::Catch2)

function(taut_test name)
  add_executable(${name} ${ARGN} $<TARGET_OBJECTS:taut_test_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ${TAUT_TEST_LIBS})
  target_compile_definitions(${name} PRIVATE TAUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # --warn NoTests: a test whose name ctest cannot pass back as a filter (a ";" splits it) fails
  # instead of passing with no test run
  catch_discover_tests(${name} TEST_PREFIX "${name}: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS "${TAUT_TEST_LABEL}")
endfunction()

# tests mirror the source: tests/engine/<folder>/, tests/scripting/, tests/render/, tests/app/
set(TAUT_TEST_LIBS taut_engine taut_fixtures)
set(TAUT_TEST_LABEL engine)
taut_test(test_engine
  engine/blas_test.cpp
  engine/dynamics/energies_test.cpp engine/dynamics/integrator_test.cpp
  engine/mesh/mesh_test.cpp engine/mesh/import_test.cpp
  engine/measure/strain_test.cpp
  engine/projection/problem_test.cpp engine/projection/anisotropic_test.cpp
  engine/solvers/ipm_test.cpp engine/solvers/local_test.cpp engine/solvers/sdpa_test.cpp engine/solvers/narain_test.cpp
  engine/solvers/contract_test.cpp engine/solvers/small_dense_test.cpp
  engine/collision/ccd_test.cpp engine/collision/convex_test.cpp engine/collision/halfspace_test.cpp
  engine/collision/response_test.cpp
  engine/step/step_test.cpp engine/step/verdict_test.cpp
  engine/step/substeps_test.cpp engine/step/fabrics_test.cpp)

set(TAUT_TEST_LIBS taut_scripting)
set(TAUT_TEST_LABEL scripting)
taut_test(test_scripting scripting/scene_test.cpp scripting/obstacle_test.cpp scripting/sandbox_test.cpp)

if(TAUT_BUILD_RENDER)
  set(TAUT_TEST_LIBS taut_render taut_scripting)
  set(TAUT_TEST_LABEL render)
  taut_test(test_render render/render_test.cpp)
  # app/frame.cpp (state to DrawMesh, camera, overlay) on scenes loaded from source
  set(TAUT_TEST_LABEL app)
  taut_test(test_app app/frame_test.cpp ${PROJECT_SOURCE_DIR}/app/frame.cpp)
endif()

# the command-line tests' limits, longer under sanitizers
math(EXPR TAUT_CLI_TIMEOUT "600 * ${TAUT_TIMEOUT_SCALE}")
math(EXPR TAUT_SNAPSHOT_TIMEOUT "120 * ${TAUT_TIMEOUT_SCALE}")
# the taut command end to end: exit codes, messages, what a run leaves
add_test(NAME "taut cli" COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/app/cli_test.sh $<TARGET_FILE:taut> ${PROJECT_SOURCE_DIR})
set_tests_properties("taut cli" PROPERTIES LABELS app TIMEOUT ${TAUT_CLI_TIMEOUT})
# fuzz targets and their regression inputs (tests/fuzz/, scripts/fuzz)
add_subdirectory(fuzz)
# faults and bad input: flag errors, failures during a run, checkpoints, signals and resume (issue 21)
add_test(NAME "taut faults" COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/app/faults_test.sh $<TARGET_FILE:taut> ${PROJECT_SOURCE_DIR})
set_tests_properties("taut faults" PROPERTIES LABELS app TIMEOUT ${TAUT_CLI_TIMEOUT})
# exports for ParaView and Blender, read back by independent readers (issue 22)
add_test(NAME "taut export" COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/app/export_test.sh $<TARGET_FILE:taut> ${PROJECT_SOURCE_DIR})
set_tests_properties("taut export" PROPERTIES LABELS app TIMEOUT ${TAUT_CLI_TIMEOUT})
# every bench at once (issue 19's CI guard): `taut bench all --quick` held to bench/guard.json, whose
# rules are correctness figures only (violation, flipped, contacts left, CCD misses, reference
# gaps, every stability cell's verdicts and finite values: the quick stability matrix of issue 17
# is part of it), never a time; then GNU parallel on two listed cells, a regression the guard must
# catch, bad input. About 100 s on 2 cores.
add_test(NAME "bench all (quick) and its guard"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/app/bench_all_test.sh $<TARGET_FILE:taut> ${PROJECT_SOURCE_DIR})
set_tests_properties("bench all (quick) and its guard" PROPERTIES LABELS app TIMEOUT ${TAUT_CLI_TIMEOUT})

# snapshot tests: fixed small scenes rendered by `taut snapshot` against stored reference frames.
# Tolerance: at most 0.5% of a frame's pixels may differ by more than 8/255 in some channel, room
# for rasterisation differences along edges between Mesa versions and GPUs (docs/snapshots.md).
# Regenerate the references: cmake --build build --target update_snapshots
if(TAUT_BUILD_RENDER)
  set(TAUT_SNAPSHOT_SCENES fold_flip overstrain obstacles floor_friction scalars)
  set(snapshot_dir ${CMAKE_CURRENT_SOURCE_DIR}/render/snapshots)
  set(update_commands)
  foreach(scene ${TAUT_SNAPSHOT_SCENES})
    add_test(NAME "snapshot ${scene}"
             COMMAND taut snapshot ${snapshot_dir}/${scene}.lua --ref ${snapshot_dir}/ref/${scene}
                     --out ${CMAKE_CURRENT_BINARY_DIR}/snapshots/${scene} --tolerance 0.005 --threshold 8)
    set_tests_properties("snapshot ${scene}" PROPERTIES LABELS snapshot TIMEOUT ${TAUT_SNAPSHOT_TIMEOUT})
    list(APPEND update_commands COMMAND taut snapshot ${snapshot_dir}/${scene}.lua --ref ${snapshot_dir}/ref/${scene} --update)
  endforeach()
  add_custom_target(update_snapshots ${update_commands} DEPENDS taut
                    COMMENT "Rewriting the snapshot references in tests/render/snapshots/ref/" VERBATIM)
endif()
