# libadpro_client: the thin client, on the wire types only.
add_library(adpro_client src/client.cc src/instance_choice.cc)
add_library(adpro::client ALIAS adpro_client)
target_include_directories(adpro_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(adpro_client PUBLIC adpro::wire Threads::Threads)
adpro_set_warnings(adpro_client)

# The `adpro` command-line tool and the simulated robot controller. They build their
# payloads from core's place-twin generator, read PCD files and write PLY pictures through core.
add_library(adpro_client_tools STATIC tools/episode_request.cc tools/reply_json.cc tools/load_benchmark.cc
  tools/scene_picture.cc)
target_include_directories(adpro_client_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(adpro_client_tools PUBLIC adpro::client adpro::core nlohmann_json::nlohmann_json)
adpro_set_warnings(adpro_client_tools)

add_executable(adpro tools/adpro_main.cc)
target_link_libraries(adpro PRIVATE adpro_client_tools CLI11::CLI11)
adpro_set_warnings(adpro)

add_executable(adpro-sim-controller tools/sim_controller_main.cc)
target_link_libraries(adpro-sim-controller PRIVATE adpro_client_tools CLI11::CLI11)
adpro_set_warnings(adpro-sim-controller)
