cmake_minimum_required(VERSION 3.25)
project(adpro VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(ADPRO_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ADPRO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ADPRO_WERROR "Treat warnings as errors" OFF)
option(ADPRO_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang; the fuzz preset)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(AdproWarnings)
include(AdproSanitizers)

# Real point clouds shipped beside the repository (PCL's test data, see tests/data/README.md).
set(ADPRO_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data/real"
    CACHE PATH "Folder with the real PCD scans used by benchmarks")

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
# PCL's io component lists VTK as optional, and Debian's VTK config fails without MPI's
# CMake targets. adpro never uses PCL's visualization, so VTK stays out.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(PCL 1.13 REQUIRED COMPONENTS common io filters)
find_package(Ceres REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)

add_subdirectory(idl)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(tools)

# cmake --install and the Debian packages (cpack -G DEB).
include(AdproInstall)

if(ADPRO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(ADPRO_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
