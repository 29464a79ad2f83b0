# A robot controller's own project, built against an installed adpro (tests/deploy/
# installed_package_test.sh): it sees only what `cmake --install` or libadpro-client-dev put
# under CMAKE_PREFIX_PATH, never the adpro source or build tree.
cmake_minimum_required(VERSION 3.25)
project(installed_controller LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(adpro_client 0.1 REQUIRED)

add_executable(installed_controller installed_controller.cc)
target_link_libraries(installed_controller PRIVATE adpro::client)
