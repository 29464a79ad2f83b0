# fastddsgen runs at build time into the build tree; the generated code becomes one
# library, adpro_idl. Nothing generated is committed.
find_program(FASTDDSGEN_EXECUTABLE fastddsgen REQUIRED)

set(idl_out ${CMAKE_CURRENT_BINARY_DIR}/generated/adpro/msg)
set(idl_sources
  ${idl_out}/adpro.cxx
  ${idl_out}/adproPubSubTypes.cxx)
set(idl_headers
  ${idl_out}/adpro.h
  ${idl_out}/adproPubSubTypes.h)

add_custom_command(
  OUTPUT ${idl_sources} ${idl_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${idl_out}
  COMMAND ${FASTDDSGEN_EXECUTABLE} -replace -cs -d ${idl_out} ${CMAKE_CURRENT_SOURCE_DIR}/adpro.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/adpro.idl
  COMMENT "fastddsgen: generating DDS types from adpro.idl"
  VERBATIM)

add_library(adpro_idl ${idl_sources} ${idl_headers})
add_library(adpro::idl ALIAS adpro_idl)
# Consumers include "adpro/msg/adpro.h" and "adpro/msg/adproPubSubTypes.h".
# Installed, imported includes are system ones anyway (and a SYSTEM install path would be
# exported relative).
target_include_directories(adpro_idl SYSTEM PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_include_directories(adpro_idl PUBLIC $<INSTALL_INTERFACE:include>)
target_include_directories(adpro_idl PRIVATE ${idl_out})
target_link_libraries(adpro_idl PUBLIC fastcdr fastrtps)
set_target_properties(adpro_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Topic names, QoS and participant creation shared by server/ and client/.
add_library(adpro_wire
  src/service_entities.cc
  src/malformed_input.cc
  src/rtps_message_check.cc
  src/guard_transport.cc
  src/dds_security.cc)
add_library(adpro::wire ALIAS adpro_wire)
target_include_directories(adpro_wire PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
find_package(OpenSSL REQUIRED)
target_link_libraries(adpro_wire PUBLIC adpro::idl spdlog::spdlog PRIVATE OpenSSL::Crypto)
adpro_set_warnings(adpro_wire)
