file(READ ${PROJECT_SOURCE_DIR}/bench/plot_bench.py TAUT_PLOT_SCRIPT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/plot_bench.py)
configure_file(plot_script.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/app/plot_script.hpp @ONLY)

add_executable(taut main.cpp run.cpp report.cpp frame.cpp bench.cpp bench_render.cpp snapshot.cpp repl.cpp ccd_queries.cpp)
target_include_directories(taut PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(taut PRIVATE taut_engine taut_scripting taut_render CLI11::CLI11 nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
