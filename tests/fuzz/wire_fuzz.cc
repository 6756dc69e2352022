// The wire-message checks of every Inbox: the input's first byte picks a topic, the rest is
// published raw on it (an in-memory bus; the DDS bus hands the same bytes to the same Inbox).
// Each Inbox has the check its process gives it (learner: chunks, sampling tables,
// heartbeats; actor: weights, tables, control; coordinator: episode reports, heartbeats,
// control; deploy: mocap frames). A message must be refused (counted, logged) or accepted,
// never crash; an accepted chunk's and weights' arrays unpack at the sizes their dims give.
#include <memory>
#include <vector>

#include "common/bus/in_memory_bus.h"
#include "common/protocol/protocol.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

namespace {

constexpr char kRun[] = "fuzz";
constexpr int kParams = 1234;  // the receiving actor's network size
constexpr int kClips = 5;      // the receiving process's motion library

struct Wire {
  std::unique_ptr<bus::Bus> bus;
  std::vector<std::unique_ptr<bus::Publisher>> out;  // by topic index
  std::unique_ptr<protocol::Inbox<wire::TrajectoryChunk>> chunks;
  std::unique_ptr<protocol::Inbox<wire::PolicyWeights>> weights;
  std::unique_ptr<protocol::Inbox<wire::SamplingTable>> tables;
  std::unique_ptr<protocol::Inbox<wire::EpisodeReport>> reports;
  std::unique_ptr<protocol::Inbox<wire::Heartbeat>> heartbeats;
  std::unique_ptr<protocol::Inbox<wire::RunControl>> control;
  std::unique_ptr<protocol::Inbox<wire::MocapFrame>> mocap;
};

// By the first input byte (the seeds of make_seeds.cc use this order).
const bus::TopicSpec* const kTopics[] = {protocol::kTrajectories.spec, protocol::kWeights.spec,
                                         protocol::kSampling.spec,     protocol::kEpisodes.spec,
                                         protocol::kHeartbeats.spec,   protocol::kControl.spec,
                                         protocol::kMocap.spec};

Wire* Make() {
  auto* w = new Wire;
  bus::InMemoryBusOptions o;
  o.run_id = kRun;
  o.domain = bus::InMemoryBus::NewDomain();
  w->bus = bus::InMemoryBus::Create(o).value();
  bus::Bus& b = *w->bus;
  w->chunks = protocol::Inbox<wire::TrajectoryChunk>::Create(b, protocol::kTrajectories, 4,
                                                             protocol::CheckChunk)
                  .value();
  w->weights = protocol::Inbox<wire::PolicyWeights>::Create(
                   b, protocol::kWeights, 4,
                   [](const wire::PolicyWeights& m) { return protocol::CheckWeights(m, kParams); })
                   .value();
  w->tables =
      protocol::Inbox<wire::SamplingTable>::Create(
          b, protocol::kSampling, 4,
          [](const wire::SamplingTable& t) { return protocol::CheckSamplingTable(t, kClips, 0); })
          .value();
  w->reports = protocol::Inbox<wire::EpisodeReport>::Create(b, protocol::kEpisodes, 4,
                                                            protocol::CheckEpisodeReport)
                   .value();
  w->heartbeats = protocol::Inbox<wire::Heartbeat>::Create(b, protocol::kHeartbeats, 4,
                                                           protocol::CheckHeartbeat)
                      .value();
  w->control =
      protocol::Inbox<wire::RunControl>::Create(b, protocol::kControl, 4, protocol::CheckRunControl)
          .value();
  w->mocap =
      protocol::Inbox<wire::MocapFrame>::Create(b, protocol::kMocap, 4, protocol::CheckMocapFrame)
          .value();
  for (const bus::TopicSpec* t : kTopics)
    w->out.push_back(b.CreatePublisher(std::string(t->name), t->qos).value());
  return w;
}

template <typename T>
void Unpack(const std::string& bytes, int64_t n) {
  std::vector<T> v(static_cast<size_t>(n));
  fuzz::Require(protocol::UnpackArray(bytes, v.data(), v.size()),
                "an accepted array has the size its dims give");
}

// Takes every queued message (the checks run inside Take).
template <typename Msg>
void Drain(protocol::Inbox<Msg>& inbox) {
  Msg m;
  while (inbox.Take(bus::Duration(0), &m)) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Wire* w = Make();
  if (size < 1) return 0;
  const int topic = data[0] % 7;
  if (!w->out[topic]->Publish(fuzz::Bytes(data + 1, size - 1), bus::Duration(0)).ok()) return 0;
  const bus::Duration now(0);
  switch (topic) {
    case 0: {
      wire::TrajectoryChunk c;
      while (w->chunks->Take(now, &c)) {
        const int64_t n = static_cast<int64_t>(c.num_envs()) * c.horizon();
        Unpack<float>(c.actor_obs(), n * c.obs_dim());
        Unpack<float>(c.critic_obs(), n * c.critic_dim());
        Unpack<float>(c.actions(), n * c.action_dim());
        Unpack<float>(c.reward(), n);
        Unpack<uint8_t>(c.failure(), n);
        Unpack<int32_t>(c.bin(), n);
        Unpack<float>(c.last_critic_obs(), static_cast<int64_t>(c.num_envs()) * c.critic_dim());
      }
      break;
    }
    case 1: {
      wire::PolicyWeights m;
      while (w->weights->Take(now, &m)) Unpack<float>(m.params(), m.num_params());
      break;
    }
    case 2:
      Drain<wire::SamplingTable>(*w->tables);
      break;
    case 3:
      Drain<wire::EpisodeReport>(*w->reports);
      break;
    case 4:
      Drain<wire::Heartbeat>(*w->heartbeats);
      break;
    case 5:
      Drain<wire::RunControl>(*w->control);
      break;
    default:
      Drain<wire::MocapFrame>(*w->mocap);
      break;
  }
  return 0;
}
