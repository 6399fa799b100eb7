add_library(taut_engine STATIC
  step/model.cpp
  step/fabrics.cpp
  blas.cpp
  mesh/generators.cpp
  mesh/import.cpp
  mesh/export.cpp
  dynamics/energies.cpp
  dynamics/backward_euler.cpp
  measure/strain.cpp
  step/step.cpp
  step/state.cpp
  step/state_io.cpp
  step/stage_integrate.cpp
  step/stage_strain.cpp
  step/stage_collide.cpp
  step/stage_finish.cpp
  step/stage_measure.cpp
  step/verdict.cpp
  step/explain.cpp
  step/substeps.cpp
  projection/problem.cpp
  projection/strain_problem.cpp
  solvers/solver.cpp
  solvers/ipm.cpp
  solvers/narain.cpp
  solvers/local.cpp
  solvers/sdpa.cpp
  collision/ccd.cpp
  collision/bvh.cpp
  collision/convex.cpp
  collision/detect.cpp
  collision/zone_projection.cpp
  collision/sdp.cpp
  collision/iiz.cpp
  collision/failsafe.cpp
  collision/response.cpp
  projection/contact_problem.cpp
  solvers/rescued.cpp
  registry.cpp
)
target_include_directories(taut_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(taut_engine PUBLIC Eigen3::Eigen taut::cholmod OpenMP::OpenMP_CXX)
# ALGLIB stays inside the engine (engine/solvers/narain.cpp); its headers are not part of our API
target_link_libraries(taut_engine PRIVATE taut::alglib)
target_link_libraries(taut_engine PRIVATE taut::sdpa)  # its headers stay in solvers/sdpa.cpp
target_link_libraries(taut_engine PRIVATE assimp::assimp)
target_link_libraries(taut_engine PRIVATE ccd)  # its headers stay in collision/convex.cpp  # its headers stay in mesh/import.cpp
