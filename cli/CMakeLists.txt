add_executable(biscale
  src/main.cpp
  src/cli_util.cpp
  src/brdf_commands.cpp
  src/svbrdf_commands.cpp
  src/chart_commands.cpp
  src/capture_commands.cpp
  src/reconstruct_commands.cpp
  src/gamut_commands.cpp
  src/map_commands.cpp
  src/print_commands.cpp
  src/render_commands.cpp
  src/render_light.cpp
  src/report_commands.cpp
)
target_link_libraries(biscale PRIVATE biscale_core biscale_charts biscale_capture biscale_reconstruct biscale_gamut biscale_mapping CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb ZLIB::ZLIB)
