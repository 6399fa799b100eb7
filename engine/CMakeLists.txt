add_library(taut_engine STATIC
  sim.cpp
  mesh/generators.cpp
  dynamics/energies.cpp
  dynamics/backward_euler.cpp
  measure/strain.cpp
  step/step.cpp
  projection/problem.cpp
  solvers/sdpa.cpp
)
target_include_directories(taut_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(taut_engine PUBLIC Eigen3::Eigen taut::cholmod OpenMP::OpenMP_CXX)
target_link_libraries(taut_engine PRIVATE taut::sdpa)  # its headers stay in solvers/sdpa.cpp
