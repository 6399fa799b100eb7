find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

add_library(taut_render STATIC
  headless.cpp
  compare.cpp
  image.cpp
  renderer.cpp
)
target_include_directories(taut_render PUBLIC ${PROJECT_SOURCE_DIR} PRIVATE /usr/include/imgui/backends)
target_link_libraries(taut_render PUBLIC Eigen3::Eigen PRIVATE OpenGL::OpenGL OpenGL::EGL PkgConfig::IMGUI PkgConfig::STB ${CMAKE_DL_LIBS})
