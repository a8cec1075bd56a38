# SQLite catalogue, HDF5 result files and engine snapshots; depends only on engine/.
find_package(SQLite3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenSSL REQUIRED)
add_library(segscale_storage catalog.cpp h5_document.cpp snapshot_file.cpp atomic_file.cpp)
target_link_libraries(segscale_storage PUBLIC segscale_engine PRIVATE SQLite::SQLite3 OpenSSL::Crypto hdf5::hdf5)
