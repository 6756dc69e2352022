// The other process of the bus tests (dds_multiprocess_test): publishes or subscribes on a
// DdsBus as told by its flags and reports on stdout, one line per event:
//   READY            the endpoint exists
//   MATCHED          a peer endpoint matched
//   PUBLISHED n=N timed_out=T
//   RECEIVED n=N bad=B in_order=0|1 last_seq=S
// Flags: --mode=pub|sub|hold|datasharing --domain=D --run=R --topic=T
//   --qos=stream|latest|best --count=N --size=BYTES --queue=N --linger=0|1
//   --transport=shm|udp --server=host:port --lease=S --localhost=0|1 --data_sharing=0|1
// It exits 0 when it did what it was told, 1 otherwise, 2 on bad flags.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "common/bus/dds_bus.h"
#include "tests/common/bus/bus_test_util.h"

namespace {

using rgmt::bus::DdsBus;
using rgmt::bus::DdsBusOptions;
using rgmt::bus::Duration;
using rgmt::bus::QosKind;

std::map<std::string, std::string> ParseFlags(int argc, char** argv) {
  std::map<std::string, std::string> flags;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0) continue;
    const size_t eq = a.find('=');
    flags[a.substr(2, eq == std::string::npos ? std::string::npos : eq - 2)] =
        eq == std::string::npos ? "1" : a.substr(eq + 1);
  }
  return flags;
}

void Say(const std::string& line) {
  std::printf("%s\n", line.c_str());
  std::fflush(stdout);
}

bool WaitMatched(const std::function<int()>& matched, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + Duration(timeout_s);
  while (matched() < 1) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

[[noreturn]] void SleepForever() {
  for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
}

int Run(std::map<std::string, std::string> f) {
  const auto get = [&f](const std::string& k, const std::string& d) {
    return f.count(k) ? f[k] : d;
  };
  DdsBusOptions o;
  o.run_id = get("run", "peer");
  o.domain_id = std::atoi(get("domain", "150").c_str());
  o.transport = get("transport", "shm") == "udp" ? rgmt::bus::DdsTransport::kUdp
                                                 : rgmt::bus::DdsTransport::kShm;
  o.discovery_server = get("server", "");
  o.localhost_only = get("localhost", "1") == "1";
  o.lease_duration_s = std::atof(get("lease", "2").c_str());
  o.data_sharing = get("data_sharing", "0") == "1";
  if (o.data_sharing) o.max_message_bytes = size_t{1} << 20;
  const std::string qos_name = get("qos", "stream");
  const QosKind qos = qos_name == "latest" ? QosKind::kLatestState
                      : qos_name == "best" ? QosKind::kBestEffort
                                           : QosKind::kStream;
  const std::string mode = get("mode", "");
  const std::string topic = get("topic", "t");
  const long count = std::atol(get("count", "1").c_str());
  const size_t size = static_cast<size_t>(std::atol(get("size", "64").c_str()));
  const int queue = std::atoi(get("queue", "4").c_str());

  auto bus = DdsBus::Create(o);
  if (!bus.ok()) {
    std::fprintf(stderr, "peer: %s\n", bus.status().ToString().c_str());
    return 1;
  }
  if (mode == "pub" || mode == "datasharing") {
    auto pub = (*bus)->CreatePublisher(topic, qos);
    if (!pub.ok()) {
      std::fprintf(stderr, "peer: %s\n", pub.status().ToString().c_str());
      return 1;
    }
    Say("READY");
    if (mode == "datasharing") SleepForever();
    if (!WaitMatched([&] { return (*pub)->NumMatched(); }, 30)) return 1;
    Say("MATCHED");
    long timed_out = 0;
    for (long i = 0; i < count; ++i) {
      const rgmt::Status s =
          (*pub)->Publish(rgmt::bus::testing::PatternMessage(i, size), Duration(30));
      if (!s.ok()) {
        std::fprintf(stderr, "peer: %s\n", s.ToString().c_str());
        ++timed_out;
      }
    }
    const rgmt::Status flushed = (*pub)->Flush(Duration(30));
    if (!flushed.ok()) std::fprintf(stderr, "peer: %s\n", flushed.ToString().c_str());
    Say("PUBLISHED n=" + std::to_string(count) + " timed_out=" + std::to_string(timed_out));
    if (get("linger", "0") == "1") SleepForever();
    return timed_out == 0 && flushed.ok() ? 0 : 1;
  }
  if (mode == "sub" || mode == "hold") {
    auto sub = (*bus)->CreateSubscriber(topic, qos, mode == "hold" ? 1 : queue);
    if (!sub.ok()) {
      std::fprintf(stderr, "peer: %s\n", sub.status().ToString().c_str());
      return 1;
    }
    Say("READY");
    if (mode == "hold") {
      if (WaitMatched([&] { return (*sub)->NumMatched(); }, 30)) Say("MATCHED");
      SleepForever();
    }
    long n = 0, bad = 0;
    bool in_order = true;
    uint64_t last = 0;
    while (n < count) {
      std::optional<std::string> m = (*sub)->Take(Duration(30));
      if (!m) break;
      uint64_t seq = 0;
      if (!rgmt::bus::testing::CheckPattern(*m, &seq) || m->size() != size) {
        ++bad;
      } else {
        if (n > 0 && seq != last + 1) in_order = false;
        if (n == 0 && qos == QosKind::kStream && seq != 0) in_order = false;
        last = seq;
      }
      ++n;
    }
    Say("RECEIVED n=" + std::to_string(n) + " bad=" + std::to_string(bad) +
        " in_order=" + (in_order ? "1" : "0") + " last_seq=" + std::to_string(last));
    return n == count && bad == 0 ? 0 : 1;
  }
  std::fprintf(stderr, "peer: unknown --mode '%s'\n", mode.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) { return Run(ParseFlags(argc, argv)); }
