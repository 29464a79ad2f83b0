# Installation (`cmake --install <build> --prefix P`) and the Debian packages (CPack), in two
# components that become two packages, as Debian splits them:
#   server      -> adpro: the server, the CLI, the simulated controller, the user tools, the
#                  default model, the Fast DDS profiles, a server.yaml that works where it is
#                  installed, the PKI script, the systemd unit, the docs;
#   client_dev  -> libadpro-client-dev: libadpro_client and the two static libraries it needs,
#                  their headers (the fastddsgen output included), and the CMake package
#                  adpro_client (find_package(adpro_client), target adpro::client).
# Not installed: the benchmarks. adpro-bench-predictor finds its GEMM reference modules by
# their build-tree path (ADPRO_GEMM_REFERENCE_DIR) and would silently fall back to the
# baseline when installed; adpro-eval, adpro-bench-inc, adpro-make-pairs and
# adpro-bench-registration default to models, configs or data in the source tree.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(adpro_share_dir ${CMAKE_INSTALL_DATADIR}/adpro)
set(adpro_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/adpro_client)

# --- server: programs and what they read at run time ------------------------------------
install(TARGETS adpro-server adpro adpro-sim-controller adpro-task adpro-register
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT server)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/ DESTINATION ${adpro_share_dir}/models COMPONENT server
  FILES_MATCHING PATTERN "config.json" PATTERN "model.safetensors")
install(FILES ${PROJECT_SOURCE_DIR}/deploy/fastdds/same_host.xml ${PROJECT_SOURCE_DIR}/deploy/fastdds/lan.xml
  DESTINATION ${adpro_share_dir}/fastdds COMPONENT server)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/deploy/security/adpro-pki DESTINATION ${adpro_share_dir}/security COMPONENT server)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/security/README.md DESTINATION ${adpro_share_dir}/security COMPONENT server)
# The unit starts /usr/bin/adpro-server with /usr/share/adpro/server.yaml: it belongs to the
# package (prefix /usr); kept in share/adpro too, for an install under another prefix.
install(FILES ${PROJECT_SOURCE_DIR}/deploy/systemd/adpro-server.service
  DESTINATION lib/systemd/system COMPONENT server)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/systemd/adpro-server.service
  DESTINATION ${adpro_share_dir}/systemd COMPONENT server)
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT server)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT server
  FILES_MATCHING PATTERN "*.md" PATTERN "benchmarks" EXCLUDE)

# deploy/server.yaml, with the one path that differs once installed: its paths are relative
# to its folder, and the models lie in share/adpro/models beside it instead of ../models. Read
# at install time, so the installed copy always follows the repository's file; an install
# fails rather than ship a config that points nowhere.
install(CODE "set(adpro_server_yaml_source \"${PROJECT_SOURCE_DIR}/deploy/server.yaml\")
set(adpro_server_yaml_dir \"${adpro_share_dir}\")" COMPONENT server)
install(CODE [[
  file(READ "${adpro_server_yaml_source}" yaml)
  string(REGEX REPLACE "(\n[ \t]*repository:[ \t]*)\\.\\./models([ \t\n#])" "\\1models\\2" installed "${yaml}")
  if(installed STREQUAL yaml)
    message(FATAL_ERROR "${adpro_server_yaml_source}: no 'repository: ../models' line to point at the installed models")
  endif()
  string(PREPEND installed "# Installed from deploy/server.yaml; model.repository is the models folder beside this file.\n")
  set(dest "$ENV{DESTDIR}${CMAKE_INSTALL_PREFIX}/${adpro_server_yaml_dir}/server.yaml")
  message(STATUS "Installing: ${dest}")
  file(WRITE "${dest}" "${installed}")
  list(APPEND CMAKE_INSTALL_MANIFEST_FILES "${dest}")
]] COMPONENT server)

# --- client_dev: libadpro_client for a controller's own build -----------------------------
set_target_properties(adpro_client PROPERTIES EXPORT_NAME client)
set_target_properties(adpro_wire PROPERTIES EXPORT_NAME wire)
set_target_properties(adpro_idl PROPERTIES EXPORT_NAME idl)
install(TARGETS adpro_client adpro_wire adpro_idl EXPORT adpro_clientTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT client_dev
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT client_dev)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/client/include/adpro/client ${PROJECT_SOURCE_DIR}/idl/include/adpro/wire
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/adpro COMPONENT client_dev)
# fastddsgen's headers are build outputs (idl/CMakeLists.txt), installed like the libraries.
install(FILES ${PROJECT_BINARY_DIR}/idl/generated/adpro/msg/adpro.h ${PROJECT_BINARY_DIR}/idl/generated/adpro/msg/adproPubSubTypes.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/adpro/msg COMPONENT client_dev)

install(EXPORT adpro_clientTargets NAMESPACE adpro:: DESTINATION ${adpro_cmake_dir} COMPONENT client_dev)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/adpro_clientConfig.cmake.in
  ${PROJECT_BINARY_DIR}/adpro_clientConfig.cmake INSTALL_DESTINATION ${adpro_cmake_dir})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/adpro_clientConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/adpro_clientConfig.cmake ${PROJECT_BINARY_DIR}/adpro_clientConfigVersion.cmake
  DESTINATION ${adpro_cmake_dir} COMPONENT client_dev)

# --- the Debian packages: cpack --config <build>/CPackConfig.cmake -G DEB -------------------
set(ADPRO_PACKAGE_MAINTAINER "adpro maintainers <maintainers@users.noreply.adpro.example>"
  CACHE STRING "Maintainer field of the Debian packages")
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME adpro)
set(CPACK_PACKAGE_VENDOR adpro)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)  # a RelWithDebInfo build would ship its debug info otherwise
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL server client_dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${ADPRO_PACKAGE_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# dpkg-shlibdeps (dpkg-dev) turns the programs' shared libraries into Depends.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)

set(CPACK_DEBIAN_SERVER_PACKAGE_NAME adpro)
set(CPACK_DEBIAN_SERVER_PACKAGE_SECTION science)
# The unit's ExecReload (systemctl reload: SIGHUP, rescan the models) runs /bin/kill, which
# Debian's minimal systems lack (procps ships it); dpkg-shlibdeps adds the libraries to it.
set(CPACK_DEBIAN_SERVER_PACKAGE_DEPENDS "procps")
# adpro-pki makes the DDS Security credentials with openssl.
set(CPACK_DEBIAN_SERVER_PACKAGE_RECOMMENDS openssl)
set(CPACK_COMPONENT_SERVER_DESCRIPTION
  "inference server for the test-time adaptive diffusion policy, over DDS
adpro-server answers robot controllers with gripper trajectories: it registers the gripper
cloud to the scene and runs observation-guided diffusion on a learned noise predictor.
Includes the adpro CLI, the simulated controller adpro-sim-controller, adpro-task and
adpro-register, the default model, Fast DDS profiles and a systemd unit.")

set(CPACK_DEBIAN_CLIENT_DEV_PACKAGE_NAME libadpro-client-dev)
set(CPACK_DEBIAN_CLIENT_DEV_PACKAGE_SECTION libdevel)
# Static libraries: a consumer links their dependencies itself (adpro_clientConfig.cmake).
set(CPACK_DEBIAN_CLIENT_DEV_PACKAGE_DEPENDS
  "libfastrtps-dev (>= 2.9), libfastcdr-dev (>= 1.0), libspdlog-dev, libfmt-dev, libssl-dev")
set(CPACK_COMPONENT_CLIENT_DEV_DESCRIPTION
  "client library of the adpro inference server (development files)
libadpro_client (static) with its wire types, headers and the CMake package adpro_client:
find_package(adpro_client) and link adpro::client to call adpro-server over DDS.")

include(CPack)
