// Found first on the include path of the header check: a pure dsh header
// that includes <mpi.h> fails to compile.
#error "a pure dsh header included <mpi.h>; only dsh/mpi/* may"
