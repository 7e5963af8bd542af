# ctest driver: a small grid swept once in one process and once under mpirun -np 2 (--mpi);
# the two results.csv must be identical, and so must every curve file.
file(REMOVE_RECURSE "${SCRATCH_DIR}")
file(MAKE_DIRECTORY "${SCRATCH_DIR}")
function(run_step)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  TIMEOUT 240)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "step failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()
run_step("${GLADIUS}" tabular --out "${SCRATCH_DIR}/tab" --episodes 200)
file(WRITE "${SCRATCH_DIR}/grid.toml"
     "algo = \"off-gladius\"\nlr_q = [1.0e-3, 2.0e-3]\nseeds = 3\niterations = 40\n"
     "batch = 32\nhidden = [8]\nlog_every = 20\n"
     "[[dataset]]\nenv = \"none\"\nname = \"tab\"\npath = \"tab\"\n")
run_step("${GLADIUS}" sweep --grid "${SCRATCH_DIR}/grid.toml" --out "${SCRATCH_DIR}/one")
# Open MPI refuses root unless told; CI runs as root. Two ranks may share one core.
set(ENV{OMPI_ALLOW_RUN_AS_ROOT} 1)
set(ENV{OMPI_ALLOW_RUN_AS_ROOT_CONFIRM} 1)
run_step("${MPIEXEC}" --oversubscribe -np 2 "${GLADIUS}" sweep --mpi
         --grid "${SCRATCH_DIR}/grid.toml" --out "${SCRATCH_DIR}/mpi")
file(READ "${SCRATCH_DIR}/one/results.csv" one)
file(READ "${SCRATCH_DIR}/mpi/results.csv" two)
if(NOT one STREQUAL two)
  message(FATAL_ERROR "results.csv differs between one process and two MPI ranks:\n${one}\n--\n${two}")
endif()
file(GLOB curves RELATIVE "${SCRATCH_DIR}/one/curves" "${SCRATCH_DIR}/one/curves/*.csv")
list(LENGTH curves count)
if(count EQUAL 0)
  message(FATAL_ERROR "the sweep wrote no curve files")
endif()
foreach(curve IN LISTS curves)
  file(READ "${SCRATCH_DIR}/one/curves/${curve}" a)
  file(READ "${SCRATCH_DIR}/mpi/curves/${curve}" b)
  if(NOT a STREQUAL b)
    message(FATAL_ERROR "curve ${curve} differs between one process and two MPI ranks")
  endif()
endforeach()
message("results.csv and ${count} curve files identical under mpirun -np 2")
