# The armopt command line: every apps/commands/cmd_*.cpp parses one subcommand's options, calls one
# library function, prints its report and maps errors to exit codes (see command.hpp). The small
# internal library holds the command registry and the gnuplot drawing of `armopt plot` (gnuplot is
# a program, not a library); everything else is in the installed libraries.
add_library(armopt_app STATIC src/command.cpp src/plot.cpp)
add_library(armopt::app ALIAS armopt_app)
# Linked only into programs (armopt, the CLI tests), so compiled as they are: position-independent
# for an executable (-fPIE) and at -O1 (the command registry and the gnuplot drawing: nothing
# hot), which lets it share their precompiled header; CLI11's headers were most of its time.
set_target_properties(armopt_app PROPERTIES POSITION_INDEPENDENT_CODE OFF)
target_compile_options(armopt_app PRIVATE -fPIE -O1)
armopt_precompile_headers(armopt_app app ${ARMOPT_PCH_APP})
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
# The command files in batches of four per translation unit: each is small, and most of its compile
# time went to instantiating the same CLI11 and nlohmann templates again (measured: four command
# files 35 s of CPU apart, 13 s together). Their helpers live in anonymous namespaces, so a name
# two command files define differently would clash here: share such helpers through core instead.
set_target_properties(armopt PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
armopt_precompile_headers(armopt app ${ARMOPT_PCH_APP})
target_link_libraries(armopt PRIVATE armopt::app armopt_warnings)
install(TARGETS armopt RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
