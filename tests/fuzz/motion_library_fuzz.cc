// The motion library reader (ParseLibrary): refuses what it cannot use with a Status; every
// clip of a library it accepts can be read frame by frame through MotionView (the sizes the
// environment relies on hold). Mode byte: see fuzz_util.h.
#include <vector>

#include "common/motion/library.h"
#include "common/motion/motion_view.h"
#include "common/sim/model.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

namespace {
void PutLe(uint64_t v, int bytes, std::string* out) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  std::string bytes;
  const std::string_view rest = fuzz::Bytes(data + 1, size - 1);
  if (data[0] & 1) {
    // A valid header (docs/motions.md: magic, version 1, payload size, CRC) over `rest`.
    bytes.assign("RGMTMLIB", 8);
    PutLe(1, 4, &bytes);
    PutLe(rest.size(), 8, &bytes);
    PutLe(motion::Crc32(rest), 4, &bytes);
    bytes += rest;
  } else {
    bytes.assign(rest);
  }
  const StatusOr<motion::MotionLibrary> library = motion::ParseLibrary(bytes, "fuzz.motionlib");
  if (!library.ok()) return 0;
  fuzz::Require(motion::ParseLibrary(motion::SerializeLibrary(*library), "again").ok(),
                "an accepted library writes and reads back");
  double qpos[sim::kNq], qvel[sim::kNv];
  float sink = 0;
  for (const motion::ClipRef& c : motion::AllClips(*library)) {
    const motion::MotionView v(library->motions(c.motion));
    fuzz::Require(
        c.start_frame >= 0 && c.num_frames >= 1 && c.start_frame + c.num_frames <= v.num_frames(),
        "clips lie inside their motion");
    for (int f = c.start_frame; f < c.start_frame + c.num_frames; ++f) {
      v.Qpos(f, qpos);
      v.Qvel(f, qvel);
      sink += v.root_pos(f)[2] + v.root_quat(f)[0] + v.joint_pos(f)[0] + v.joint_vel(f)[0] +
              v.root_lin_vel(f)[0] + v.root_ang_vel(f)[0];
      for (int b = 0; b < sim::kNumTracked; ++b) {
        sink += v.body_pos(f, b)[0] + v.body_quat(f, b)[3] + v.body_lin_vel(f, b)[2] +
                v.body_ang_vel(f, b)[2];
      }
    }
  }
  volatile float keep = sink;
  (void)keep;
  return 0;
}
