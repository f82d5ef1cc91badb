# The compiled parts of the master and of the rig emulator (README.md here and in ../rig):
#   libmvpcore.so       the master's stepping core (stepping_core.c), loaded by python/mvp/cosim/core.py
#   mvp-rig-emulator    the rig emulator in C (../rig/rig_emulator.c), started by `python -m mvp rig`
# Built by `make fmus` (python/mvp/fmu/build.py) into fmus/build/.
cmake_minimum_required(VERSION 3.10)
project(mvpcore C)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(ADAPTER_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../adapter)
set(RIG_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../rig)

add_library(mvpcore SHARED stepping_core.c)
# bit-identity with the Python loop: no fused multiply-add, no value-changing optimisation
target_compile_options(mvpcore PRIVATE -ffp-contract=off -fno-fast-math -Wall -Wextra)
target_link_libraries(mvpcore PRIVATE m)
set_target_properties(mvpcore PROPERTIES PREFIX "lib" OUTPUT_NAME "mvpcore")

add_executable(mvp-rig-emulator ${RIG_DIR}/rig_emulator.c ${ADAPTER_DIR}/frame.c)
target_include_directories(mvp-rig-emulator PRIVATE ${ADAPTER_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(mvp-rig-emulator PRIVATE -ffp-contract=off -fno-fast-math -Wall -Wextra)
target_link_libraries(mvp-rig-emulator PRIVATE m ${CMAKE_DL_LIBS})

install(TARGETS mvpcore LIBRARY DESTINATION .)
install(TARGETS mvp-rig-emulator RUNTIME DESTINATION .)
