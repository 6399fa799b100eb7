# Fuzz targets (issue 21). Each TARGET_fuzz.cpp defines LLVMFuzzerTestOneInput:
#   fuzz_replay_TARGET   (every build) runs it on files: the seed corpora and every input a fuzzer
#                        found (tests/fuzz/regressions/TARGET/), as the ctest "fuzz regressions";
#   fuzz_TARGET          (TAUT_FUZZ=ON, clang) the libFuzzer binary; scripts/fuzz builds and runs it.
set(fuzz_libs_scene taut_scripting)
set(fuzz_libs_mesh taut_engine)
set(fuzz_libs_ccd taut_app)
set(fuzz_libs_repl taut_app)
foreach(t scene mesh ccd repl)
  add_executable(fuzz_replay_${t} ${t}_fuzz.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_${t} PRIVATE ${fuzz_libs_${t}})
  target_include_directories(fuzz_replay_${t} PRIVATE ${PROJECT_SOURCE_DIR})
  if(TAUT_FUZZ)
    add_executable(fuzz_${t} ${t}_fuzz.cpp)
    target_link_libraries(fuzz_${t} PRIVATE ${fuzz_libs_${t}})
    target_include_directories(fuzz_${t} PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()

# the seeds (what ships) and the regressions (what fuzzing found), replayed in every build
set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions)
add_test(NAME "fuzz regressions: scene"
         COMMAND fuzz_replay_scene ${PROJECT_SOURCE_DIR}/assets/scenes ${PROJECT_SOURCE_DIR}/tests/scripting/scenes
                 ${regressions}/scene)
add_test(NAME "fuzz regressions: mesh" COMMAND fuzz_replay_mesh ${regressions}/mesh)
add_test(NAME "fuzz regressions: ccd" COMMAND fuzz_replay_ccd ${regressions}/ccd)
add_test(NAME "fuzz regressions: repl" COMMAND fuzz_replay_repl ${regressions}/repl)
set_tests_properties("fuzz regressions: scene" "fuzz regressions: mesh" "fuzz regressions: ccd"
                     "fuzz regressions: repl" PROPERTIES LABELS fuzz TIMEOUT 600)
