cmake_minimum_required(VERSION 3.22)
# C is enabled because Debian's VTK config asks for MPI's C component.
project(cubist VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(CUBIST_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CUBIST_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(CUBIST_BUILD_APPS "Build the cubist command" ON)
# Sanitizers for the whole build (scripts/test --sanitize): "address,undefined". Any report
# aborts the process (no recovery), so a test that triggers one fails.
set(CUBIST_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
# libFuzzer targets of every parser (scripts/fuzz): needs clang; implies address,undefined.
option(CUBIST_FUZZ "Build the libFuzzer targets in fuzz/ (clang)" OFF)

if(CUBIST_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CUBIST_FUZZ needs clang (scripts/fuzz configures it)")
  endif()
  set(CUBIST_SANITIZE "address,undefined")
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(CUBIST_SANITIZE)
  add_compile_options(-fsanitize=${CUBIST_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${CUBIST_SANITIZE})
  # -O1 -g1 after the build type's flags: line tables are enough for the reports' stacks, and
  # the sanitizer build (CI's second half) compiles in about 60% of -O2 -g's time.
  add_compile_options(-O1 -g1)
endif()

# --- Dependencies, all found here, in the order that Debian 12's packages need
#     (see ../shared/notes/debian-build.md): TBB -> jsoncpp -> MPI -> VTK -> OpenVDB -> ...
find_package(Threads REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(jsoncpp CONFIG REQUIRED)
find_package(MPI REQUIRED COMPONENTS C)
find_package(VTK REQUIRED COMPONENTS
  CommonCore CommonDataModel IOImage IOXML IOLegacy ImagingCore IOParallel FiltersCore)
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio video)
find_package(OpenEXR CONFIG REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)

include(cmake/cubist_module.cmake)

add_subdirectory(modules/core)
add_subdirectory(modules/volume)
add_subdirectory(modules/analysis)
add_subdirectory(modules/solids)
add_subdirectory(modules/growth)
add_subdirectory(modules/draw)
add_subdirectory(modules/style)
add_subdirectory(modules/render)
add_subdirectory(modules/gl)
add_subdirectory(modules/output)
add_subdirectory(modules/pipeline)
if(CUBIST_BUILD_APPS)
  add_subdirectory(apps/viewer)
  add_subdirectory(apps/cubist)
endif()
if(CUBIST_FUZZ)
  add_subdirectory(fuzz)
endif()

if(CUBIST_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(CUBIST_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
