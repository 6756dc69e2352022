// Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/): small, real
// inputs made by the project's own writers from the shipped motions (no LAFAN1 data):
//   build/tests/fuzz_make_seeds tests/fuzz/corpus
// Re-run when a format changes; the seeds are committed.
#include <google/protobuf/text_format.h>

#include <filesystem>
#include <iostream>

#include "common/config/config.h"
#include "common/motion/csv_reader.h"
#include "common/motion/import.h"
#include "common/motion/library.h"
#include "common/nn/adam.h"
#include "common/nn/network_io.h"
#include "common/protocol/protocol.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "tests/common/nn/test_configs.h"

using namespace rgmt;

namespace {

std::string g_out;

void Put(const std::string& target, const std::string& name, const std::string& bytes) {
  const std::string dir = g_out + "/" + target;
  std::filesystem::create_directories(dir);
  RGMT_CHECK(WriteFileAtomic(dir + "/" + name, bytes).ok()) << dir << "/" << name;
}

std::string Mode(char mode, const std::string& rest) { return std::string(1, mode) + rest; }

template <typename Msg>
std::string Wire(char topic, const std::string& topic_name, Msg m) {
  protocol::HeaderStamper stamper("fuzz", "seed");
  stamper.Stamp(topic_name, m.mutable_header());
  return std::string(1, topic) + m.SerializeAsString();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_seeds OUT_DIR (tests/fuzz/corpus)\n";
    return 2;
  }
  g_out = argv[1];

  // motion_csv: the first 4 frames of each shipped motion.
  auto importer = motion::Importer::Create().value();
  motion::MotionLibrary library = motion::NewLibrary(motion::ImportOptions().max_clip_s);
  for (const std::string& path : motion::ShippedMotionFiles()) {
    motion::CsvMotion csv = motion::ReadMotionCsv(path).value();
    csv.num_frames = std::min(csv.num_frames, 4);
    csv.values.resize(static_cast<size_t>(csv.num_frames) * motion::kCsvColumns);
    const std::string stem = std::filesystem::path(path).stem().string();
    Put("motion_csv", stem + ".csv", motion::FormatMotionCsv(csv));
    if (library.motions_size() < 1) {
      motion::ImportOptions o;
      o.source = "seed";
      RGMT_CHECK(motion::AddMotion(importer->ImportCsv(csv, stem, path, o).value(), &library).ok());
    }
  }
  // motion_library: a one-motion, 4-frame library, whole (mode 0) and as a payload (mode 1).
  const std::string lib = motion::SerializeLibrary(library);
  Put("motion_library", "one_motion", Mode(0, lib));
  Put("motion_library", "one_motion_payload", Mode(1, lib.substr(24)));

  // config: the shipped configs, and one with overrides.
  const std::string configs = std::string(RGMT_SOURCE_DIR) + "/deploy/configs/";
  for (const char* name :
       {"small.textproto", "stage1_paper.textproto", "experiments/no_star.textproto"}) {
    std::string text = ReadFile(configs + name).value();
    Put("config", std::filesystem::path(name).stem().string(), text);
  }
  Put("config", "small_with_sets",
      ReadFile(configs + "small.textproto").value() +
          std::string("\0ppo.gamma=0.98\0policy.actor_hidden_dims=[8, 4]", 47));

  // weights: a small actor + critic + Adam state (a checkpoint's shape), whole and without CRC.
  const config::PolicyConfig pc = nn::testing::SmallConfig();
  const nn::PolicyIo io = nn::testing::SmallIo();
  nn::Policy actor(pc, io, 1);
  nn::Critic critic(pc, io.obs_dim(), 2);
  nn::WeightsFile file = nn::MakeWeightsFile(actor, &critic);
  nn::AddAdamState("actor", nn::Adam(actor.num_params(), nn::AdamOptions()), &file);
  file.SetInt("learner.version", 7);
  const std::string w = nn::EncodeWeights(file);
  Put("weights", "small_checkpoint", Mode(0, w));
  Put("weights", "small_checkpoint_payload", Mode(1, w.substr(0, w.size() - 4)));

  // wire: one message of each topic, stamped for run "fuzz", with small arrays.
  {
    wire::TrajectoryChunk c;
    c.set_num_envs(1);
    c.set_horizon(2);
    c.set_obs_dim(2);
    c.set_critic_dim(1);
    c.set_action_dim(1);
    const std::string f2(2 * 4, '\0'), f4(4 * 4, '\0'), b2(2, '\0');
    c.set_actor_obs(f4);
    c.set_critic_obs(f2);
    c.set_actions(f2);
    c.set_mean(f2);
    c.set_std(f2);
    c.set_log_prob(f2);
    c.set_reward(f2);
    c.set_failure(b2);
    c.set_timeout(b2);
    c.set_diverged(b2);
    c.set_role(b2);
    c.set_clip(f2);
    c.set_bin(f2);
    c.set_last_critic_obs(std::string(4, '\0'));
    auto* e = c.add_episodes();
    e->set_clip(1);
    e->set_start_bin(2);
    e->set_end_bin(3);
    e->set_length(10);
    Put("wire", "chunk", Wire(0, protocol::kTrajectories.name(), c));
    wire::PolicyWeights pw;
    pw.set_version(3);
    pw.set_num_params(1234);  // wire_fuzz.cc's receiving network
    pw.set_params(std::string(1234 * 4, '\0'));
    Put("wire", "weights", Wire(1, protocol::kWeights.name(), pw));
    wire::SamplingTable t;
    t.set_through_version(2);
    t.set_library_clips(5);
    t.add_acquisition_clips(0);
    t.add_acquisition_clips(3);
    t.add_consolidation_clips(4);
    t.add_probabilities(0.25);
    t.add_probabilities(0.75);
    Put("wire", "sampling", Wire(2, protocol::kSampling.name(), t));
    wire::EpisodeReport r;
    r.set_actor_id(1);
    r.set_policy_version(2);
    *r.add_episodes() = *e;
    Put("wire", "episodes", Wire(3, protocol::kEpisodes.name(), r));
    wire::Heartbeat h;
    h.set_actor_id(1);
    h.set_num_envs(3);
    h.set_num_acquisition(2);
    h.set_num_consolidation(1);
    h.set_state(wire::Heartbeat::COLLECTING);
    Put("wire", "heartbeat", Wire(4, protocol::kHeartbeats.name(), h));
    wire::RunControl rc;
    rc.set_command(wire::RunControl::STOP);
    rc.set_learner_version(5);
    Put("wire", "control", Wire(5, protocol::kControl.name(), rc));
    wire::MocapFrame m;
    m.set_frame(9);
    m.set_timestamp_s(0.2);
    for (int i = 0; i < 3; ++i) m.add_root_pos(0.1 * i);
    m.add_root_quat(1);
    for (int i = 0; i < 3; ++i) m.add_root_quat(0);
    for (int i = 0; i < 29; ++i) m.add_joint_pos(0.01 * i);
    Put("wire", "mocap", Wire(6, protocol::kMocap.name(), m));
  }

  // run_db: a database with one row in each table, as the coordinator and learner write them.
  {
    const std::string db_path = g_out + "/run.db.tmp";
    for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(db_path + s);
    {
      auto db = store::RunDb::Open(db_path, store::Mode::kReadWrite).value();
      RGMT_CHECK(db->UpsertRun({"seed", 1.0, "run_id: \"seed\"", 1, "STAGE1"}).ok());
      store::MotionRow m;
      m.id = 0;
      m.name = "stand";
      m.source = "seed";
      m.fps = 50;
      m.frames = 4;
      RGMT_CHECK(db->UpsertMotions({m}).ok());
      store::ClipRow c;
      c.id = 0;
      c.frames = 4;
      c.set = store::ClipSet::kMastered;
      c.completion_rate = 0.5;
      c.role = "acquisition";
      RGMT_CHECK(db->UpsertClips({c}).ok());
      store::BinRow b;
      b.role = "acquisition";
      b.ema = 0.25;
      b.visits = 3;
      b.probability = 1;
      RGMT_CHECK(db->UpsertBins({b}).ok());
      store::ActorRow a;
      a.actor_id = "0";
      a.host = "seed";
      a.pid = 1;
      a.envs = 4;
      RGMT_CHECK(db->UpsertActor(a).ok());
      store::IterationRow it;
      it.iteration = 1;
      it.samples = 32;
      it.mean_episode_length = 12;
      RGMT_CHECK(db->UpsertIteration(it).ok());
    }
    Put("run_db", "one_row_each", ReadFile(db_path).value());
    for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(db_path + s);
  }
  std::cout << "seeds written to " << g_out << "\n";
  return 0;
}
