# A separate project that uses an installed libfacemuscle through find_package.
cmake_minimum_required(VERSION 3.21)
project(facemuscle_consumer C)
find_package(facemuscle 0.7 REQUIRED)
add_executable(consumer_shared main.c)
target_link_libraries(consumer_shared PRIVATE facemuscle::facemuscle)
add_executable(consumer_static main.c)
# No "m" here: the static target must bring the libraries it needs itself.
target_link_libraries(consumer_static PRIVATE facemuscle::facemuscle_static)
