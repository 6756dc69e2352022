// Bus throughput: trajectory-sized messages through our TypedPublisher / DdsBus /
// TypedSubscriber against bare Fast DDS (a DataWriter and a DataReader of the same BytesType
// with the same QoS, built from common/bus/dds_qos.h), publisher here and subscriber in a
// second process, over shared memory. Prints, for each, MB/s and messages/s (best round: the
// machine may be shared) and the CPU time of publisher + subscriber per message (median
// round: robust to load), and the bus / raw ratios.
//   bus_bench [--rounds=3] [--sizes=1048576,4194304,17473536] [--mb=400] [--domain=D]
//             [--only=raw|typed] [--depth=N] [--heartbeat=S] [--segment_mb=N] [--secure]
// --secure: the cost of DDS-Security (docs/security.md): the baseline is then the open bus
// ("typed") and the measured one the same bus secured by a fresh `rgmt security init` folder
// (an actor publishing trajectories to the learner: authenticated, signed, AES-GCM encrypted).
// The paper-config chunk: 24 steps x 64 envs x (1728 actor obs + 1021 critic obs + 29 x 3
// + 8) float32 = 17,473,536 bytes.
// This benchmark includes Fast DDS headers for its baseline: the one exception outside
// common/bus.
#include <google/protobuf/wrappers.pb.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/bus/bytes_type.h"
#include "common/bus/dds_bus.h"
#include "common/bus/dds_qos.h"
#include "common/bus/security.h"
#include "common/bus/shm_cleanup.h"
#include "common/bus/typed.h"
#include "tests/bench/bench_util.h"
#include "tests/common/bus/bus_test_util.h"

namespace {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::types::ReturnCode_t;
using rgmt::bus::Clock;
using rgmt::bus::Duration;
using rgmt::bus::QosKind;

constexpr size_t kChunkBytes = size_t{24} * 64 * (1728 + 1021 + 29 * 3 + 8) * 4;
constexpr int kWarmup = 3;
constexpr double kWait = 120;  // s

using rgmt::bench::ParseFlags;
using rgmt::bench::Say;

double Seconds(Clock::time_point a, Clock::time_point b) { return Duration(b - a).count(); }

// CPU seconds (user + system, all threads) this process has used.
double CpuSeconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Overrides of DdsBusOptions for experiments (--depth, --heartbeat, --segment_mb); the
// subscriber process gets the same ones.
std::map<std::string, std::string>& Overrides() {
  static std::map<std::string, std::string> overrides;
  return overrides;
}

// Mode "secure": the typed bus with DDS-Security, on the actors' trajectory topic.
bool IsTyped(const std::string& mode) { return mode == "typed" || mode == "secure"; }
std::string TopicOf(const std::string& mode) { return mode == "secure" ? "trajectories" : "typed"; }

rgmt::bus::DdsBusOptions BusOptions(int domain, const std::string& run,
                                    const std::string& role = "") {
  rgmt::bus::DdsBusOptions o;
  if (!role.empty() && Overrides().count("security_dir")) {
    o.security_dir = Overrides().at("security_dir");
    o.security_role = role;
  }
  o.run_id = run;
  o.domain_id = domain;
  o.transport = rgmt::bus::DdsTransport::kShm;  // RuntimeConfig defaults: 64 MiB segment
  const auto& ov = Overrides();
  if (ov.count("depth")) o.stream_depth = std::atoi(ov.at("depth").c_str());
  if (ov.count("heartbeat")) o.heartbeat_period_s = std::atof(ov.at("heartbeat").c_str());
  if (ov.count("segment_mb"))
    o.shm_segment_bytes = std::strtoull(ov.at("segment_mb").c_str(), nullptr, 10) << 20;
  return o;
}

std::vector<std::string> OverrideFlags() {
  std::vector<std::string> flags;
  for (const auto& [k, v] : Overrides()) flags.push_back("--" + k + "=" + v);
  return flags;
}

// A bare Fast DDS participant with DdsBus's participant QoS and the BytesType.
struct BareParticipant {
  dds::DomainParticipant* participant = nullptr;
  dds::Topic* topic = nullptr;
  dds::TypeSupport type;

  bool Create(const rgmt::bus::DdsBusOptions& o) {
    rgmt::bus::DisableIntraprocessDelivery();
    dds::DomainParticipantQos pq;
    if (!rgmt::bus::MakeParticipantQos(o, &pq).ok()) return false;
    participant =
        dds::DomainParticipantFactory::get_instance()->create_participant(o.domain_id, pq);
    if (participant == nullptr) return false;
    type = dds::TypeSupport(new rgmt::bus::BytesType(o.max_message_bytes));
    type.register_type(participant);
    topic = participant->create_topic(rgmt::bus::FullTopicName(o.run_id, "raw"),
                                      type.get_type_name(), dds::TopicQos());
    return topic != nullptr;
  }
  ~BareParticipant() {
    if (participant == nullptr) return;
    participant->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }
};

// Subscriber process: receives kWarmup + count messages of `size` bytes; says WARM after the
// warm-up and "DONE bad=B cpu=S" after the rest (S: CPU seconds since WARM).
int RunSubscriber(const std::string& mode, int domain, const std::string& run, size_t size,
                  int count) {
  const rgmt::bus::DdsBusOptions o = BusOptions(domain, run, mode == "secure" ? "learner" : "");
  int bad = 0;
  double cpu_at_warm = 0;
  if (IsTyped(mode)) {
    auto bus = rgmt::bus::DdsBus::Create(o);
    if (!bus.ok()) return 1;
    auto sub = rgmt::bus::TypedSubscriber<google::protobuf::BytesValue>::Create(
        **bus, TopicOf(mode), QosKind::kStream, 2);
    if (!sub.ok()) return 1;
    Say("READY");
    google::protobuf::BytesValue m;  // reused: how a learner takes its chunks
    for (int i = 0; i < kWarmup + count; ++i) {
      if (!(*sub)->Take(Duration(kWait), &m)) return 1;
      if (m.value().size() != size) ++bad;
      if (i + 1 == kWarmup) {
        cpu_at_warm = CpuSeconds();
        Say("WARM");
      }
    }
  } else {
    BareParticipant p;
    if (!p.Create(o)) return 1;
    dds::Subscriber* s = p.participant->create_subscriber(dds::SubscriberQos());
    dds::DataReader* reader =
        s->create_datareader(p.topic, rgmt::bus::MakeReaderQos(QosKind::kStream, o));
    if (reader == nullptr) return 1;
    Say("READY");
    dds::WaitSet wait_set;
    reader->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
    wait_set.attach_condition(reader->get_statuscondition());
    rgmt::bus::BytesSample sample;
    dds::SampleInfo info;
    int received = 0;
    while (received < kWarmup + count) {
      dds::ConditionSeq active;
      wait_set.wait(active, Duration_t(0.25));
      while (received < kWarmup + count &&
             reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        if (sample.in.size() != size) ++bad;
        if (++received == kWarmup) {
          cpu_at_warm = CpuSeconds();
          Say("WARM");
        }
      }
    }
    wait_set.detach_condition(reader->get_statuscondition());
  }
  Say("DONE bad=" + std::to_string(bad) + " cpu=" + std::to_string(CpuSeconds() - cpu_at_warm));
  return bad == 0 ? 0 : 1;
}

struct Result {
  double mb_per_s = 0;
  double msgs_per_s = 0;
  double cpu_ms_per_msg = 0;      // publisher + subscriber CPU time per message
  double pub_cpu_ms_per_msg = 0;  // of which the publisher's
};

// The S of a "DONE bad=B cpu=S" line.
double CpuOf(const std::string& done) {
  const size_t at = done.find("cpu=");
  return at == std::string::npos ? 0 : std::atof(done.c_str() + at + 4);
}

// One timed run: starts the subscriber process, publishes kWarmup + count messages, and
// times from the first counted publish to the subscriber's DONE.
std::optional<Result> RunPublisher(const std::string& mode, const std::string& self, int domain,
                                   size_t size, int count, std::vector<pid_t>* children) {
  const std::string run = rgmt::bus::testing::UniqueRunId("bench-" + mode);
  const rgmt::bus::DdsBusOptions o = BusOptions(domain, run, mode == "secure" ? "actor" : "");
  rgmt::bus::testing::ChildProcess sub;
  std::vector<std::string> argv = {self,
                                   "--role=sub",
                                   "--mode=" + mode,
                                   "--domain=" + std::to_string(domain),
                                   "--run=" + run,
                                   "--size=" + std::to_string(size),
                                   "--count=" + std::to_string(count)};
  for (const std::string& f : OverrideFlags()) argv.push_back(f);
  if (!sub.Start(argv)) return std::nullopt;
  children->push_back(sub.pid());
  if (!sub.WaitForLine("READY", kWait)) return std::nullopt;
  const std::string payload = rgmt::bus::testing::PatternMessage(1, size);
  Clock::time_point start;
  Clock::time_point end;
  double cpu_start = 0;
  double cpu_end = 0;
  std::optional<std::string> done;
  const auto wait_matched = [](const std::function<int()>& matched) {
    const auto deadline = Clock::now() + std::chrono::seconds(60);
    while (matched() < 1 && Clock::now() < deadline) usleep(10000);
    return matched() >= 1;
  };
  if (IsTyped(mode)) {
    auto bus = rgmt::bus::DdsBus::Create(o);
    if (!bus.ok()) return std::nullopt;
    auto pub = rgmt::bus::TypedPublisher<google::protobuf::BytesValue>::Create(**bus, TopicOf(mode),
                                                                               QosKind::kStream);
    if (!pub.ok()) return std::nullopt;
    google::protobuf::BytesValue msg;
    msg.set_value(payload);
    if (!wait_matched([&] { return (*pub)->NumMatched(); })) return std::nullopt;
    for (int i = 0; i < kWarmup; ++i) {
      if (!(*pub)->Publish(msg, Duration(kWait)).ok()) return std::nullopt;
    }
    if (!sub.WaitForLine("WARM", kWait)) return std::nullopt;
    start = Clock::now();
    cpu_start = CpuSeconds();
    for (int i = 0; i < count; ++i) {
      if (!(*pub)->Publish(msg, Duration(kWait)).ok()) return std::nullopt;
    }
    done = sub.WaitForLine("DONE", kWait);
    end = Clock::now();
    cpu_end = CpuSeconds();
  } else {
    BareParticipant p;
    if (!p.Create(o)) return std::nullopt;
    dds::Publisher* publisher = p.participant->create_publisher(dds::PublisherQos());
    dds::DataWriter* writer =
        publisher->create_datawriter(p.topic, rgmt::bus::MakeWriterQos(QosKind::kStream, o));
    if (writer == nullptr) return std::nullopt;
    if (!wait_matched([&] {
          dds::PublicationMatchedStatus st;
          writer->get_publication_matched_status(st);
          return st.current_count;
        })) {
      return std::nullopt;
    }
    rgmt::bus::BytesSample sample;
    sample.out = payload;
    // the same retry-on-full loop as DdsPublisher: write blocks one slice at a time
    const auto write = [&] {
      for (;;) {
        const ReturnCode_t rc =
            writer->write(&sample, eprosima::fastrtps::rtps::InstanceHandle_t());
        if (rc == ReturnCode_t::RETCODE_OK) return true;
        if (rc != ReturnCode_t::RETCODE_TIMEOUT && rc != ReturnCode_t::RETCODE_OUT_OF_RESOURCES) {
          return false;
        }
      }
    };
    for (int i = 0; i < kWarmup; ++i) {
      if (!write()) return std::nullopt;
    }
    if (!sub.WaitForLine("WARM", kWait)) return std::nullopt;
    start = Clock::now();
    cpu_start = CpuSeconds();
    for (int i = 0; i < count; ++i) {
      if (!write()) return std::nullopt;
    }
    done = sub.WaitForLine("DONE", kWait);
    end = Clock::now();
    cpu_end = CpuSeconds();
  }
  if (!done || sub.Wait(kWait) != 0) return std::nullopt;
  const double s = Seconds(start, end);
  const double cpu = cpu_end - cpu_start + CpuOf(*done);
  return Result{static_cast<double>(size) * count / s / 1e6, count / s, 1e3 * cpu / count,
                1e3 * (cpu_end - cpu_start) / count};
}

int RunDriver(const std::map<std::string, std::string>& flags, const std::string& self) {
  const auto get = [&](const std::string& k, const std::string& d) {
    auto it = flags.find(k);
    return it == flags.end() ? d : it->second;
  };
  const int rounds = std::max(1, std::atoi(get("rounds", "3").c_str()));
  const double total_mb = std::atof(get("mb", "400").c_str());
  const int domain = flags.count("domain") ? std::atoi(get("domain", "0").c_str())
                                           : rgmt::bus::testing::TestDomainId();
  std::vector<size_t> sizes;
  const std::string list = get("sizes", "1048576,4194304," + std::to_string(kChunkBytes));
  for (size_t at = 0; at < list.size();) {
    const size_t comma = std::min(list.find(',', at), list.size());
    sizes.push_back(std::strtoull(list.substr(at, comma - at).c_str(), nullptr, 10));
    at = comma + 1;
  }
  std::vector<pid_t> children;
  const bool secure = flags.count("secure") > 0;
  std::string security_dir;
  if (secure) {
    security_dir = "/tmp/rgmt_bus_bench_security_" + std::to_string(::getpid());
    if (rgmt::Status st = rgmt::bus::InitSecurityDir(security_dir, {}); !st.ok()) {
      std::fprintf(stderr, "bus_bench: %s\n", st.ToString().c_str());
      return 1;
    }
    Overrides()["security_dir"] = security_dir;
    std::printf(
        "bus_bench --secure: \"raw\" columns are the open bus, \"bus\" the same bus with "
        "DDS-Security\n");
  }
  const std::string base_mode = secure ? "typed" : "raw", bus_mode = secure ? "secure" : "typed";
  const rgmt::bus::DdsBusOptions o = BusOptions(domain, "x");
  std::printf(
      "bus_bench: SHM only, %zu MiB segment, stream QoS (reliable, keep-all, depth %d, "
      "heartbeat %.3f s), publisher and subscriber in two processes, domain %d, best of "
      "%d round(s)\n",
      o.shm_segment_bytes >> 20, o.stream_depth, o.heartbeat_period_s, domain, rounds);
  std::printf("%10s %5s | %8s %8s %9s | %8s %8s %9s | %10s %10s\n", "bytes", "msgs", "raw MB/s",
              "raw msg/s", "raw cpu ms", "bus MB/s", "bus msg/s", "bus cpu ms", "MB/s ratio",
              "cpu ratio");
  int failures = 0;
  for (size_t size : sizes) {
    const int count = std::max(10, static_cast<int>(total_mb * 1e6 / static_cast<double>(size)));
    Result best_raw, best_bus;
    std::vector<double> raw_cpu, bus_cpu;
    for (int r = 0; r < rounds; ++r) {
      const std::string only = get("only", "");
      std::optional<Result> raw =
          only == "typed" ? Result{}
                          : RunPublisher(base_mode, self, domain, size, count, &children);
      std::optional<Result> bus =
          only == "raw" ? Result{} : RunPublisher(bus_mode, self, domain, size, count, &children);
      if (!raw || !bus) {
        std::fprintf(stderr, "bus_bench: a run of %zu-byte messages failed\n", size);
        ++failures;
        continue;
      }
      if (raw->mb_per_s > best_raw.mb_per_s) best_raw = *raw;
      if (bus->mb_per_s > best_bus.mb_per_s) best_bus = *bus;
      raw_cpu.push_back(raw->cpu_ms_per_msg);
      bus_cpu.push_back(bus->cpu_ms_per_msg);
      std::fprintf(stderr,
                   "  round %d, %zu bytes: raw %.0f MB/s, cpu ms/msg %.2f (pub %.2f); bus %.0f "
                   "MB/s, cpu ms/msg %.2f (pub %.2f)\n",
                   r + 1, size, raw->mb_per_s, raw->cpu_ms_per_msg, raw->pub_cpu_ms_per_msg,
                   bus->mb_per_s, bus->cpu_ms_per_msg, bus->pub_cpu_ms_per_msg);
    }
    if (raw_cpu.empty()) continue;
    const auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    const double rc = median(raw_cpu), bc = median(bus_cpu);
    std::printf("%10zu %5d | %8.0f %8.1f %9.2f | %8.0f %8.1f %9.2f | %10.2f %10.2f\n", size, count,
                best_raw.mb_per_s, best_raw.msgs_per_s, rc, best_bus.mb_per_s, best_bus.msgs_per_s,
                bc, best_raw.mb_per_s > 0 ? best_bus.mb_per_s / best_raw.mb_per_s : 0.0,
                rc > 0 ? bc / rc : 0.0);
    std::fflush(stdout);
  }
  rgmt::bus::ShmCleanupOptions clean;
  clean.min_age_s = 0;
  clean.only_pids = children;
  (void)rgmt::bus::RemoveLeftoverShmFiles(clean);
  if (!security_dir.empty()) {
    std::error_code ec;
    std::filesystem::remove_all(security_dir, ec);
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::map<std::string, std::string> flags = ParseFlags(argc, argv);
  for (const char* k : {"depth", "heartbeat", "segment_mb", "security_dir"}) {
    if (flags.count(k)) Overrides()[k] = flags.at(k);
  }
  auto get = [&](const std::string& k) {
    auto it = flags.find(k);
    return it == flags.end() ? std::string() : it->second;
  };
  if (get("role") == "sub") {
    return RunSubscriber(get("mode"), std::atoi(get("domain").c_str()), get("run"),
                         std::strtoull(get("size").c_str(), nullptr, 10),
                         std::atoi(get("count").c_str()));
  }
  char self[4096];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof(self) - 1);
  if (n <= 0) return 1;
  return RunDriver(flags, std::string(self, static_cast<size_t>(n)));
}
