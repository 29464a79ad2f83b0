# adpro-server: the DDS service around core's serving engine. It knows the wire types and
# core's public serving API, nothing of registration or predictor internals.
add_library(adpro_server_lib STATIC
  src/server_config.cc
  src/heap_arenas.cc
  src/wire_conversion.cc
  src/denoise_service.cc
  src/matched_readers.cc
  src/model_control_service.cc
  src/server_metrics.cc
  src/systemd_notifier.cc)
target_include_directories(adpro_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Operations (docs/operations.md): Prometheus metrics over prometheus-cpp's civetweb
# exposer, and sd_notify from libsystemd (Debian: prometheus-cpp-dev, libsystemd-dev).
find_package(prometheus-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
target_link_libraries(adpro_server_lib
  PUBLIC adpro::serving adpro::wire
  PRIVATE yaml-cpp prometheus-cpp::pull PkgConfig::LIBSYSTEMD)
adpro_set_warnings(adpro_server_lib)

add_executable(adpro-server src/main.cc)
target_link_libraries(adpro-server PRIVATE adpro_server_lib CLI11::CLI11)
adpro_set_warnings(adpro-server)
