# fixedtime C controllers. Targets: fixedtime_c (static library, position
# independent so that it links into a shared plugin such as a ros2_control
# controller), example (the paper's closed loop), bench (timing loop).
cmake_minimum_required(VERSION 3.10)
project(fixedtime_c C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

add_library(fixedtime_c STATIC ft_ftnsm.c ft_anftsmc.c ft_ctc.c ft_step.c ft_twolink.c ft_linalg.c)
target_include_directories(fixedtime_c PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(fixedtime_c PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # no fused multiply-add: the same roundings as the Python simulator
  target_compile_options(fixedtime_c PUBLIC -ffp-contract=off)
  target_compile_options(fixedtime_c PRIVATE -Wall -Wextra -Wpedantic)
endif()
find_library(FT_MATH_LIBRARY m)
if(FT_MATH_LIBRARY)
  target_link_libraries(fixedtime_c PUBLIC ${FT_MATH_LIBRARY})
endif()

add_executable(example example.c)
target_link_libraries(example PRIVATE fixedtime_c)
add_executable(bench ft_bench.c)
target_link_libraries(bench PRIVATE fixedtime_c)
