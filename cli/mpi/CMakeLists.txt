# skinbank-mpi: `build` and `augment --manifest` spread over the ranks of an MPI job. A separate
# executable so that skinbank does not load MPI; it alone includes <mpi.h>.
add_executable(skinbank-mpi main.cpp)
target_link_libraries(skinbank-mpi PRIVATE skinbank_cli_support MPI::MPI_CXX)
