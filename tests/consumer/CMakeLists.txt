# An outside project using an installed endocast through find_package.
cmake_minimum_required(VERSION 3.13)
project(endocast_consumer C)
find_package(endocast 0.1 CONFIG REQUIRED)
add_executable(consumer_shared consumer.c)
target_link_libraries(consumer_shared PRIVATE endocast::endocast)
add_executable(consumer_static consumer.c)
target_link_libraries(consumer_static PRIVATE endocast::endocast_static)
