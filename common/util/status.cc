#include "common/util/status.h"

namespace rgmt {

const char* StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "ok";
    case StatusCode::kInvalidArgument:
      return "invalid argument";
    case StatusCode::kNotFound:
      return "not found";
    case StatusCode::kFailedPrecondition:
      return "failed precondition";
    case StatusCode::kDataLoss:
      return "data loss";
    case StatusCode::kUnavailable:
      return "unavailable";
    case StatusCode::kDeadlineExceeded:
      return "deadline exceeded";
    case StatusCode::kInternal:
      return "internal";
    case StatusCode::kCancelled:
      return "cancelled";
    case StatusCode::kResourceExhausted:
      return "resource exhausted";
    case StatusCode::kAborted:
      return "aborted";
  }
  return "unknown";
}

std::string Status::ToString() const {
  if (ok()) return "ok";
  return std::string(StatusCodeName(code_)) + ": " + message_;
}

Status Status::WithPrefix(const std::string& prefix) const {
  if (ok()) return *this;
  return Status(code_, prefix + ": " + message_);
}

namespace internal {
void CheckFailed(const char* file, int line, const char* func, const char* cond,
                 const std::string& detail) {
  std::fprintf(stderr, "%s:%d: CHECK failed in %s: %s%s%s\n", file, line, func, cond,
               detail.empty() ? "" : ": ", detail.c_str());
  std::fflush(stderr);
  std::abort();
}
}  // namespace internal

}  // namespace rgmt

#ifdef RGMT_SANITIZE
// The -DRGMT_SANITIZE=ON build's defaults for every binary (in this file: every binary links
// it). They are for findings inside Debian's Fast DDS 2.9.1 and Open MPI, not in rgmt
// (docs/fuzzing.md):
// - Fast DDS's RTPSWriter destructor deletes an object through a base of another size
//   (new-delete-type-mismatch, at every writer's deletion);
// - PKI-DH does not free the peer certificate of a handshake that fails (a stranger with
//   another CA's certificate). That stack runs through libcrypto, built without frame
//   pointers: the fast unwinder stops in it, so the suppression names the module. The slow
//   unwinder would reach PKIDH's frames, but it deadlocks in a malloc called from libgcc's
//   unwinder (llvmpipe's JIT registering frames: every OSMesa render and report hung);
// - Mesa's OSMesa keeps 640 bytes of its first OSMesaMakeCurrent past OSMesaDestroyContext
//   (once per process, also when the context is released first);
// - Open MPI: see learner/learner_ranks.cc (IgnoreLeaks, and the leak check before
//   MPI_Finalize). Checked there, a rank shows one leak that is not rgmt's: 32 bytes that
//   PMIx's pmix_hash_fetch allocates for a caller on Open MPI's thread, which drops them.
extern "C" const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
extern "C" const char* __lsan_default_suppressions() {
  return "leak:eprosima::fastrtps::rtps::security::PKIDH::begin_handshake_reply\n"
         "leak:eprosima::fastrtps::rtps::security::PKIDH::process_handshake\n"
         "leak:libcrypto.so\n"
         "leak:libOSMesa.so\n"
         "leak:pmix_hash_fetch\n";
}
#endif
