cmake_minimum_required(VERSION 3.25)
project(taut VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(TAUT_BUILD_TESTS "Build the Catch2 test suite" ON)
option(TAUT_BUILD_RENDER "Build the EGL/OpenGL renderer" ON)

add_compile_options(-Wall -Wextra)

# scripts/sanitize: "address,undefined" (GCC or clang) or "thread" (clang with libomp, whose
# runtime ThreadSanitizer understands); empty for the ordinary build.
set(TAUT_SANITIZE "" CACHE STRING "Sanitizers to build with (-fsanitize=...), e.g. address,undefined or thread")
if(TAUT_SANITIZE)
  add_compile_options(-fsanitize=${TAUT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${TAUT_SANITIZE})
  # every executable: Mesa's driver stays loaded, so that its leaks keep their names (the file says why)
  add_library(taut_keep_modules OBJECT ${PROJECT_SOURCE_DIR}/tests/sanitize/keep_modules.cpp)
  link_libraries(taut_keep_modules)
endif()
# scripts/fuzz (clang): libFuzzer targets in tests/fuzz/; all code is built with libFuzzer's
# coverage instrumentation so that the fuzzer sees inside the libraries, not just its targets
option(TAUT_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(TAUT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
# sanitizers run the tests several times slower
if(TAUT_SANITIZE)
  set(TAUT_TIMEOUT_SCALE 4)
else()
  set(TAUT_TIMEOUT_SCALE 1)
endif()

# engine dependencies: no GL, no Lua
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
add_library(taut::cholmod INTERFACE IMPORTED)
target_include_directories(taut::cholmod INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(taut::cholmod INTERFACE ${CHOLMOD_LIBRARY})
# ALGLIB (libalglib-dev): no CMake config; its headers sit in include/libalglib
find_path(ALGLIB_INCLUDE_DIR optimization.h PATH_SUFFIXES libalglib REQUIRED)
find_library(ALGLIB_LIBRARY alglib REQUIRED)
add_library(taut::alglib INTERFACE IMPORTED)
target_include_directories(taut::alglib SYSTEM INTERFACE ${ALGLIB_INCLUDE_DIR})
target_link_libraries(taut::alglib INTERFACE ${ALGLIB_LIBRARY})
# SDPA 7.3 (libsdpa-dev): a static libsdpa.a with no CMake or pkg-config file. It calls MUMPS'
# dmumps_c and BLAS/LAPACK (dgemm_, dsyev_, dpotrf_, ...) and uses pthreads. The shared
# libdmumps_seq brings its own dependencies (mumps_common_seq, pord, mpiseq, scotch, gfortran),
# so sdpa + dmumps_seq + openblas + pthread is the whole link line; only the sequential MUMPS is
# linked although the package also pulls the MPI one. OpenBLAS (which holds LAPACK too) comes
# with libsdpa-dev (it depends on libopenblas-pthread-dev); plain -llapack -lblas resolve to
# OpenBLAS' alternatives here and do not link on their own, so there is no fallback to them.
find_path(SDPA_INCLUDE_DIR sdpa_call.h PATH_SUFFIXES sdpa REQUIRED)
find_library(SDPA_LIBRARY NAMES libsdpa.a sdpa REQUIRED)
find_library(DMUMPS_SEQ_LIBRARY dmumps_seq REQUIRED)
find_library(OPENBLAS_LIBRARY openblas REQUIRED)
find_package(Threads REQUIRED)
# mesh import (OBJ, PLY, STL, glTF)
find_package(assimp REQUIRED)
# convex obstacles: GJK and MPR (libccd, target `ccd`)
find_package(ccd REQUIRED)
add_library(taut::sdpa INTERFACE IMPORTED)
target_include_directories(taut::sdpa SYSTEM INTERFACE ${SDPA_INCLUDE_DIR})
target_link_libraries(taut::sdpa INTERFACE ${SDPA_LIBRARY} ${DMUMPS_SEQ_LIBRARY} ${OPENBLAS_LIBRARY} Threads::Threads)

# scripting
find_package(Lua 5.4 EXACT REQUIRED)

# app
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_subdirectory(engine)
add_subdirectory(bench)
add_subdirectory(scripting)
if(TAUT_BUILD_RENDER)
  add_subdirectory(render)
endif()
add_subdirectory(app)

if(TAUT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
