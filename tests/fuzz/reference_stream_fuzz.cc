// The live mocap buffer of `rgmt deploy` (deploy/robot/reference_stream.h) under any stream: the
// input is a list of operations, one opcode byte each, then its operands' bytes:
//   0: Add a frame: t, root_pos[3], root_quat[4] and the first 4 joints as doubles (the raw
//      bytes: NaN, infinities and denormals included), a 64-bit frame number, a sender
//      byte (one of 3 names) and a clock advance byte (now += byte / 256 s);
//   1: Step at now (+= one policy step); 2: advance now by a byte / 16 s (a stall);
//   3: At(k) for k from a byte, in [-L, L].
// Properties: every Add is counted once by what it returned (malformed, duplicate, late,
// restart, accepted); gaps never go negative; At() gives finite samples with a unit root
// quaternion whenever the buffer holds a frame.
#include <cmath>
#include <cstring>
#include <string>

#include "deploy/robot/reference_stream.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

namespace {

struct Reader {
  const uint8_t* p;
  size_t n;
  bool Take(void* out, size_t k) {
    if (n < k) return false;
    std::memcpy(out, p, k);
    p += k;
    n -= k;
    return true;
  }
};

void CheckSample(const deploy::RefSample& s) {
  const deploy::RefFrame& f = s.frame;
  bool finite = std::isfinite(f.t);
  double qn = 0;
  for (double v : f.root_pos) finite = finite && std::isfinite(v);
  for (double v : f.root_quat) qn += v * v;
  for (double v : f.joints) finite = finite && std::isfinite(v);
  for (double v : s.lin_vel) finite = finite && std::isfinite(v);
  for (double v : s.ang_vel) finite = finite && std::isfinite(v);
  fuzz::Require(finite, "At() gives finite values");
  fuzz::Require(std::abs(qn - 1.0) < 1e-6, "At() gives a unit root quaternion");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  deploy::ReferenceOptions options;
  deploy::ReferenceBuffer buffer(options, /*live=*/true);
  Reader in{data, size};
  const char* senders[] = {"mocap-a", "mocap-b", ""};
  int64_t returned[6] = {};
  double now = 0;
  uint8_t op = 0;
  while (in.Take(&op, 1)) {
    switch (op % 4) {
      case 0: {
        deploy::RefFrame f;
        double values[12];
        uint64_t number = 0;
        uint8_t sender = 0, advance = 0;
        if (!in.Take(values, sizeof(values)) || !in.Take(&number, 8) || !in.Take(&sender, 1) ||
            !in.Take(&advance, 1)) {
          break;
        }
        f.t = values[0];
        for (int i = 0; i < 3; ++i) f.root_pos[i] = values[1 + i];
        for (int i = 0; i < 4; ++i) f.root_quat[i] = values[4 + i];
        for (int i = 0; i < 4; ++i) f.joints[i] = values[8 + i];
        now += advance / 256.0;
        ++returned[static_cast<int>(buffer.Add(f, number, senders[sender % 3], now))];
        break;
      }
      case 1:
        now += options.dt;
        buffer.Step(now);
        break;
      case 2: {
        uint8_t b = 0;
        if (in.Take(&b, 1)) now += b / 16.0;
        break;
      }
      case 3: {
        uint8_t b = 0;
        if (!in.Take(&b, 1)) break;
        const int k = b % (2 * options.half_window + 1) - options.half_window;
        if (buffer.size() > 0) CheckSample(buffer.At(k));
        break;
      }
    }
  }
  using Added = deploy::ReferenceBuffer::Added;
  const deploy::StreamCounters& c = buffer.counters();
  fuzz::Require(c.malformed == returned[static_cast<int>(Added::kMalformed)],
                "each malformed frame is counted");
  fuzz::Require(c.duplicates == returned[static_cast<int>(Added::kDuplicate)],
                "each duplicate is counted");
  fuzz::Require(c.late == returned[static_cast<int>(Added::kLate)], "each late frame is counted");
  fuzz::Require(c.restarts == returned[static_cast<int>(Added::kRestarted)],
                "each restart is counted");
  fuzz::Require(c.out_of_order == returned[static_cast<int>(Added::kOutOfOrder)],
                "each out-of-order frame is counted");
  fuzz::Require(c.received == returned[static_cast<int>(Added::kAccepted)] +
                                  returned[static_cast<int>(Added::kOutOfOrder)] +
                                  returned[static_cast<int>(Added::kRestarted)],
                "every accepted frame is received");
  fuzz::Require(c.gaps >= 0, "gaps never go negative");
  if (buffer.size() > 0) CheckSample(buffer.At(0));
  return 0;
}
