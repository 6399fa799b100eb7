# Run at every build (app/CMakeLists.txt, target taut_version): writes OUT, the tool's version as
# `git describe` gives it, only when it changed, so that nothing rebuilds for nothing. Outside a
# git checkout (a source tarball) the version is the project's own, marked so.
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${SOURCE_DIR}
                OUTPUT_VARIABLE describe
                RESULT_VARIABLE rc
                OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT rc EQUAL 0 OR describe STREQUAL "")
  set(describe "${PROJECT_VERSION} (not a git checkout)")
else()
  set(describe "${PROJECT_VERSION}-g${describe}")
endif()
set(text "// Generated at build time by cmake/version.cmake.\nnamespace taut {\nconst char* tool_version() { return \"${describe}\"; }\n}  // namespace taut\n")
if(EXISTS ${OUT})
  file(READ ${OUT} old)
else()
  set(old "")
endif()
if(NOT old STREQUAL text)
  file(WRITE ${OUT} "${text}")
endif()
