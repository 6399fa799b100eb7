add_executable(taut main.cpp run.cpp report.cpp frame.cpp)
target_link_libraries(taut PRIVATE taut_engine taut_scripting taut_render CLI11::CLI11 nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
