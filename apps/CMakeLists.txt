# The armopt command line: every apps/commands/cmd_*.cpp parses one subcommand's options, calls one
# library function, prints its report and maps errors to exit codes (see command.hpp). The small
# internal library holds the command registry and the gnuplot drawing of `armopt plot` (gnuplot is
# a program, not a library); everything else is in the installed libraries.
add_library(armopt_app STATIC src/command.cpp src/plot.cpp)
add_library(armopt::app ALIAS armopt_app)
target_include_directories(armopt_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(armopt_app
  PUBLIC armopt::arm_optimal_control armopt::identification armopt::control armopt::dynamics armopt::core CLI11::CLI11
         nlohmann_json::nlohmann_json
  PRIVATE armopt_warnings)

# A new command needs no edit here or in main.cpp.
file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/cmd_*.cpp)
add_executable(armopt main.cpp ${command_sources})
# The command files only parse options and print (the work is in the libraries, at the build
# type's level): -O1 compiles them about a third faster, most of their time being CLI11's headers.
target_compile_options(armopt PRIVATE -O1)
target_link_libraries(armopt PRIVATE armopt::app armopt_warnings)
install(TARGETS armopt RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
