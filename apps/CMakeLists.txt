# The armopt command line and the glue that ties the three modules to arm problems (problem
# files, arm dynamics behind the optimal_control interface, fit files). Examples use the glue too.
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(armopt_app STATIC ${app_sources})
add_library(armopt::app ALIAS armopt_app)
target_include_directories(armopt_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(armopt_app
  PUBLIC armopt::dynamics armopt::optimal_control armopt::identification CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE armopt_warnings)

# Every apps/commands/cmd_*.cpp registers one subcommand (see command.hpp); a new command needs no
# edit here or in main.cpp.
file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/cmd_*.cpp)
add_executable(armopt main.cpp ${command_sources})
target_link_libraries(armopt PRIVATE armopt::app armopt_warnings)
install(TARGETS armopt RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
