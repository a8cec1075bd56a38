# Shared by the DEM benchmarks that time LIGGGHTS and LAMMPS (source it): the particle-steps
# per second of one of their runs, from the log line "Loop time of T on P procs for N steps with
# M atoms" that both print.
#   reference_rate LOGFILE
reference_rate() {
  sed -n 's/^Loop time of \([0-9.e+-]*\) on .* for \([0-9]*\) steps with \([0-9]*\) atoms.*/\1 \2 \3/p' "$1" |
    awk '{printf "%.4g", $2 * $3 / $1}'
}
