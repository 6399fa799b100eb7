add_library(taut_scripting STATIC
  sandbox.cpp
  source_map.cpp
  scene_loader.cpp
)
target_include_directories(taut_scripting PUBLIC ${PROJECT_SOURCE_DIR} ${LUA_INCLUDE_DIR})
target_link_libraries(taut_scripting PUBLIC taut_engine ${LUA_LIBRARIES})
