# cubist_module(NAME name [PUBLIC deps...] [PRIVATE deps...])
# Declares the library cubist_<name>, alias cubist::<name>, from modules/<name>/src/*.cpp with
# public headers in modules/<name>/include. One call per module; nothing else.
function(cubist_module NAME)
  cmake_parse_arguments(M "" "" "PUBLIC;PRIVATE" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  add_library(cubist_${NAME} STATIC ${_srcs})
  add_library(cubist::${NAME} ALIAS cubist_${NAME})
  target_include_directories(cubist_${NAME}
    PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(cubist_${NAME} PUBLIC ${M_PUBLIC} PRIVATE ${M_PRIVATE})
  target_compile_options(cubist_${NAME} PRIVATE -Wall -Wextra -Wno-deprecated-declarations)
  set_target_properties(cubist_${NAME} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
