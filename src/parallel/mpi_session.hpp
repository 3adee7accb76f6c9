#pragma once
// MPI initialisation and finalisation for the executable, kept here so that nothing outside src/parallel/
// includes mpi.h.
namespace dem {

class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  // Ends every rank with this status (an error seen by one rank must never leave the others hanging).
  [[noreturn]] void abort(int status) const;

 private:
  int rank_ = 0, size_ = 1;
};

}  // namespace dem
