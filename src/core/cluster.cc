#include "core/cluster.h"

#include <algorithm>
#include <cstdlib>

#include "core/error.h"

#ifdef SUPERL_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only
#include <mpi.h>
#endif

namespace superl::cluster {

namespace {
bool started = false;
int my_rank = 0, my_size = 1;
int64_t sent = 0;

// an MPI launcher's environment: OpenMPI's, MPICH's or a PMI's
bool launched() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}
}  // namespace

bool built_with_mpi() {
#ifdef SUPERL_MPI
  return true;
#else
  return false;
#endif
}

int rank() { return my_rank; }
int size() { return my_size; }
int64_t bytes_sent() { return sent; }

#ifdef SUPERL_MPI

std::string init(int* argc, char*** argv) {
  if (started || !launched()) return "";
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  // errors come back as codes, and the code below turns them into superl::Error
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  MPI_Comm_rank(MPI_COMM_WORLD, &my_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &my_size);
  started = true;
  return "";
}

void finalize() {
  if (!started) return;
  MPI_Finalize();
  started = false;
}

void abort(int code) {
  if (started) MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);
}

namespace {
void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, text, &len);
  throw Error(std::string("MPI ") + what + " failed on rank " + std::to_string(my_rank) + ": " +
              std::string(text, static_cast<size_t>(len)));
}
}  // namespace

void broadcast(std::string& bytes) {
  if (my_size == 1) return;
  uint64_t n = bytes.size();
  check(MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD), "broadcast");
  if (my_rank != 0) bytes.resize(n);
  // in pieces below 2^31 bytes, MPI's int counts
  for (uint64_t at = 0; at < n;) {
    const int piece = static_cast<int>(std::min<uint64_t>(n - at, 1u << 30));
    check(MPI_Bcast(&bytes[at], piece, MPI_BYTE, 0, MPI_COMM_WORLD), "broadcast");
    at += static_cast<uint64_t>(piece);
  }
  if (my_rank == 0) sent += static_cast<int64_t>(n) * (my_size - 1);
}

void send(int to, int tag, const std::string& bytes) {
  SUPERL_CHECK(bytes.size() < (1ull << 31), "an MPI message of 2 GB or more");
  check(MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, to, tag, MPI_COMM_WORLD),
        "send");
  sent += static_cast<int64_t>(bytes.size());
}

namespace {
MPI_Request pending = MPI_REQUEST_NULL;
}

void start_send(int to, int tag, const std::string& bytes) {
  SUPERL_CHECK(pending == MPI_REQUEST_NULL, "a second pending MPI send");
  SUPERL_CHECK(bytes.size() < (1ull << 31), "an MPI message of 2 GB or more");
  check(MPI_Isend(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, to, tag,
                  MPI_COMM_WORLD, &pending),
        "send");
  sent += static_cast<int64_t>(bytes.size());
}

void finish_send() {
  if (pending == MPI_REQUEST_NULL) return;
  check(MPI_Wait(&pending, MPI_STATUS_IGNORE), "send");
}

std::string receive(int tag, int* from) {
  MPI_Status status;
  check(MPI_Probe(MPI_ANY_SOURCE, tag, MPI_COMM_WORLD, &status), "probe");
  int n = 0;
  MPI_Get_count(&status, MPI_BYTE, &n);
  std::string bytes(static_cast<size_t>(n), '\0');
  check(MPI_Recv(bytes.data(), n, MPI_BYTE, status.MPI_SOURCE, tag, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE),
        "receive");
  if (from) *from = status.MPI_SOURCE;
  return bytes;
}

bool waiting(int tag, int* from) {
  int flag = 0;
  MPI_Status status;
  check(MPI_Iprobe(MPI_ANY_SOURCE, tag, MPI_COMM_WORLD, &flag, &status), "probe");
  if (flag && from) *from = status.MPI_SOURCE;
  return flag != 0;
}

#else  // one process

std::string init(int*, char***) {
  // an MPI launcher started several copies of a superl that cannot talk to each other: each
  // would train the whole run on its own
  const char* n = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (!n) n = std::getenv("PMI_SIZE");
  if (n && std::atoi(n) > 1)
    return "this superl was built without MPI (no mpicxx at build time: install libopenmpi-dev "
           "and rebuild), so it cannot run as " + std::string(n) + " ranks; run it without mpirun";
  return "";
}
void finalize() {}
void abort(int code) { std::_Exit(code); }
void broadcast(std::string&) {}
void send(int, int, const std::string&) { SUPERL_CHECK(false, "send without MPI"); }
void start_send(int, int, const std::string&) { SUPERL_CHECK(false, "send without MPI"); }
void finish_send() {}
std::string receive(int, int*) {
  SUPERL_CHECK(false, "receive without MPI");
  return {};
}
bool waiting(int, int*) { return false; }

#endif

}  // namespace superl::cluster
