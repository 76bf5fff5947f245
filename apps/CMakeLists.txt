# Everything that touches OpenCV, fmt, CLI11, yaml-cpp or dataset layouts. Nothing here is part of
# the exported package interface.
find_package(fmt 9 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d)

add_subdirectory(dataset)   # undergrowth_dataset: dataset folders, rasters, atomic output
add_subdirectory(render)    # undergrowth_render: maps and figures
add_subdirectory(sim)       # undergrowth_sim: the field simulator
add_subdirectory(adapters)  # undergrowth_adapters: stereo and visual-odometry front ends
add_subdirectory(experiments)  # undergrowth_experiments: the paper's experiments on the simulator
add_subdirectory(cli)       # the `undergrowth` executable
