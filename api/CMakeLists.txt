# JSON and HTTP mapping, and the command line: the outermost layer.
add_library(segscale_api
  json/scene_json.cpp
  json/campaign.cpp
  json/result_json.cpp
  json/result_h5.cpp
  cli/commands.cpp
  cli/report.cpp
  http/http_server.cpp
)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(segscale_api PUBLIC segscale_server segscale_engine nlohmann_json::nlohmann_json
  PRIVATE CLI11::CLI11 PkgConfig::HTTPLIB)

add_executable(segscale cli/main.cpp)
target_link_libraries(segscale PRIVATE segscale_api)
set_target_properties(segscale PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
