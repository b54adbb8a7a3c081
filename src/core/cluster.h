// the processes of an `mpirun -np K ./superl train ...`: a thin layer over MPI (Debian's
// OpenMPI) that the rest of superl reads without MPI's headers. Built without MPI (no mpicxx
// at build time), or started without mpirun, superl is one process: rank 0 of size 1, and
// every call here is a no-op or an error that cannot be reached.
//
// Messages are byte strings (core/serial.h encodes them): a broadcast from rank 0, and tagged
// point-to-point messages. bytes_sent() counts what this process sent, for reports.
#pragma once
#include <cstdint>
#include <string>

namespace superl::cluster {

// MPI_Init_thread (funneled: only the thread that called init talks to MPI) when built with MPI
// and started by an MPI launcher; else nothing. Once, first thing in main. Returns "" or why
// this process cannot run as launched (several ranks of a superl built without MPI)
std::string init(int* argc, char*** argv);
// MPI_Finalize when init started MPI
void finalize();
// MPI_Abort over every rank (a process that cannot go on, and whose peers wait for it)
[[noreturn]] void abort(int code);

bool built_with_mpi();
int rank();  // 0 without MPI
int size();  // 1 without MPI

// rank 0's bytes to every rank: rank 0 passes its message, the others receive it into `bytes`
void broadcast(std::string& bytes);
void send(int to, int tag, const std::string& bytes);
// a send that returns at once: `bytes` must stay alive and unchanged until finish_send(),
// which waits for it (a no-op without one pending); one pending send at a time
void start_send(int to, int tag, const std::string& bytes);
void finish_send();
// the next message with `tag` from any rank (blocking); *from its sender
std::string receive(int tag, int* from);
// whether a message with `tag` is waiting (never blocks); *from its sender
bool waiting(int tag, int* from);

int64_t bytes_sent();  // by this process, broadcasts counted once per receiver

}  // namespace superl::cluster
