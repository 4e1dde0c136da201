"""IceT from source for dsh-bench: unpacked and built once into a cache folder.

    prefix = icet_build.ensure(source, kind, cache, run)   # kind: "native" (mpicc) or "smpi" (smpicc)

source is IceT's source tree or an archive of it (.tar.gz, .tgz, .tar.xz, .zip). The cache
key is the archive's SHA-256 (a folder's: its files' names, sizes and modification times),
so another source builds anew beside the old one. IceT is never copied into the repository.

The SimGrid build gets one patch, in the cache copy only, applied and checked here: IceT's
MPI layer (src/communication/mpi.c) duplicates the communicator it is given, twice per
context (icetCreateMPICommunicator, then icetCreateContext's Duplicate). Under SimGrid 3.32
creating a communicator at 1024 simulated ranks, by MPI_Comm_dup or MPI_Comm_split, takes
40-70 s of real time (and MPI_Comm_dup ~530 s of simulated time), so the patched layer uses
the communicator it is given and does not free it. That is safe in dsh-bench: IceT and dsh
(which runs with duplicate_communicator = false there) never have messages in flight at the
same time, since every frame of either is a complete collective call between barriers.
"""
import glob
import hashlib
import os
import shutil
import tarfile
import zipfile

SMPI_PATCH = [
    ("src/communication/mpi.c",
     "    MPI_Comm_dup(mpi_comm, (MPI_Comm *)comm->data);",
     "    /* dsh-bench, SimGrid build: use the communicator as given (creating one costs\n"
     "     * ~1 min of real time per call at 1024 simulated ranks in SimGrid 3.32) */\n"
     "    *(MPI_Comm *)comm->data = mpi_comm;"),
    ("src/communication/mpi.c",
     "    MPI_Comm_free((MPI_Comm *)self->data);",
     "    /* dsh-bench, SimGrid build: the communicator was not duplicated */"),
]


def source_key(source):
    h = hashlib.sha256()
    if os.path.isdir(source):
        for dirpath, dirnames, filenames in sorted(os.walk(source)):
            dirnames[:] = sorted(d for d in dirnames if d != ".git")
            for f in sorted(filenames):
                p = os.path.join(dirpath, f)
                st = os.stat(p)
                h.update(("%s %d %d\n" % (os.path.relpath(p, source), st.st_size, int(st.st_mtime))).encode())
    else:
        with open(source, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()[:12]


def find_top(folder):
    """The folder holding IceT's top CMakeLists.txt (PROJECT(ICET ...))."""
    for dirpath, _, filenames in os.walk(folder):
        if "CMakeLists.txt" in filenames and os.path.isdir(os.path.join(dirpath, "src", "ice-t")):
            return dirpath
    raise RuntimeError("no IceT source tree (CMakeLists.txt beside src/ice-t) under %s" % folder)


def unpack(source, dest):
    if os.path.exists(dest):
        return find_top(dest)
    tmp = dest + ".part"
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    if os.path.isdir(source):
        shutil.copytree(source, os.path.join(tmp, "icet"), ignore=shutil.ignore_patterns(".git"))
    elif zipfile.is_zipfile(source):
        with zipfile.ZipFile(source) as z:
            z.extractall(tmp)
    else:
        with tarfile.open(source) as t:
            if hasattr(tarfile, "data_filter"):  # Python >= 3.11.4: no links or paths out of tmp
                t.extractall(tmp, filter="data")
            else:
                t.extractall(tmp)
    os.rename(tmp, dest)
    return find_top(dest)


def patch_for_smpi(top):
    for rel, old, new in SMPI_PATCH:
        p = os.path.join(top, rel)
        text = open(p).read()
        if text.count(old) != 1:
            raise RuntimeError("IceT patch for SimGrid: %r not found once in %s (another IceT version?)" % (old.strip(), p))
        open(p, "w").write(text.replace(old, new))


def ensure(source, kind, cache, run):
    """Builds and installs IceT (kind "native": mpicc; "smpi": smpicc) once; returns the prefix."""
    root = os.path.join(cache, source_key(source))
    prefix = os.path.join(root, kind, "install")
    stamp = os.path.join(prefix, ".built")
    if os.path.exists(stamp):
        return prefix
    src = unpack(source, os.path.join(root, "src-" + kind))
    if kind == "smpi" and not os.path.exists(os.path.join(root, "src-smpi.patched")):
        patch_for_smpi(src)
        open(os.path.join(root, "src-smpi.patched"), "w").write("\n".join(r for r, _, _ in SMPI_PATCH) + "\n")
    build = os.path.join(root, kind, "build")
    cc, cxx = ("smpicc", "smpicxx") if kind == "smpi" else ("mpicc", "mpicxx")
    run(["cmake", "-S", src, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_C_COMPILER=" + cc,
         "-DCMAKE_CXX_COMPILER=" + cxx, "-DICET_USE_OPENGL=OFF", "-DICET_USE_OPENGL3=OFF", "-DICET_BUILD_TESTING=OFF",
         "-DBUILD_TESTING=OFF", "-DCMAKE_INSTALL_PREFIX=" + prefix])
    run(["cmake", "--build", build])
    run(["cmake", "--install", build])
    if not glob.glob(os.path.join(prefix, "lib", "libIceTCore.*")):
        raise RuntimeError("IceT built, but no libIceTCore under %s/lib" % prefix)
    open(stamp, "w").write(source + "\n")
    return prefix


def libraries(prefix):
    """Absolute paths of IceT's shared libraries (for --cfg=smpi/privatize-libs)."""
    return [os.path.join(prefix, "lib", "libIceTCore.so"), os.path.join(prefix, "lib", "libIceTMPI.so")]
