# SQLite catalogue and HDF5 result files (issue 6); depends only on engine/.
add_library(segscale_storage INTERFACE)
target_link_libraries(segscale_storage INTERFACE segscale_engine)
