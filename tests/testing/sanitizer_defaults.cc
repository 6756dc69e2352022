// The sanitizers' defaults of the -DRGMT_SANITIZE=ON build, compiled into every executable of
// that build (the top CMakeLists.txt adds this object to each; no library carries it, so no
// layer of rgmt names the third-party code below). They are for findings inside Debian's
// Fast DDS 2.9.1, OpenSSL, Mesa and Open MPI, not in rgmt (docs/fuzzing.md):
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
