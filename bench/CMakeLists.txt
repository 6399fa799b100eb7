# Scenes and problems built in code, for the benches (app/bench*.cpp) and the test suite.
add_library(taut_fixtures STATIC fixtures.cpp)
target_link_libraries(taut_fixtures PUBLIC taut_engine)
