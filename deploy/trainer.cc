#include "deploy/trainer.h"

#include <google/protobuf/text_format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "actor/rollout_worker.h"
#include "common/env/env.h"
#include "common/metrics_log/metrics_logger.h"
#include "common/motion/library.h"
#include "common/nn/network_io.h"
#include "common/sim/sampler.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "common/util/log.h"
#include "deploy/evaluate.h"
#include "learner/pace.h"
#include "learner/ppo_learner.h"

namespace rgmt::deploy {
namespace {

using Clock = std::chrono::steady_clock;

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Clip ids in the database are positions in AllClips(library).
StatusOr<std::vector<motion::ClipRef>> ClipsOfSet(learner::MotionSet set, const std::vector<motion::ClipRef>& all,
                                                  store::RunDb* db) {
  std::vector<motion::ClipRef> out;
  if (set == learner::MotionSet::kNone) return out;
  if (set == learner::MotionSet::kFull) {
    for (const motion::ClipRef& c : all) {
      if (c.num_frames >= 2) out.push_back(c);
    }
    return out;
  }
  RGMT_ASSIGN_OR_RETURN(std::vector<store::ClipRow> rows, db->ListClips());
  const bool want_m = set == learner::MotionSet::kMastered || set == learner::MotionSet::kMasteredAndChallenging;
  const bool want_c = set == learner::MotionSet::kChallenging || set == learner::MotionSet::kMasteredAndChallenging;
  for (const store::ClipRow& r : rows) {
    if (r.id < 0 || r.id >= static_cast<int64_t>(all.size()) || all[r.id].num_frames < 2) continue;
    if ((want_m && r.set == store::ClipSet::kMastered) || (want_c && r.set == store::ClipSet::kChallenging)) {
      out.push_back(all[r.id]);
    }
  }
  if (out.empty()) {
    return FailedPreconditionError(db->path() + ": no " + learner::MotionSetName(set) +
                                   " clips; run `rgmt stratify --checkpoint CKPT --run-dir RUN` first");
  }
  return out;
}

// Records the library's motions and clips once (keeps an existing stratification).
Status RecordLibrary(const motion::MotionLibrary& lib, const std::vector<motion::ClipRef>& all, store::RunDb* db) {
  RGMT_ASSIGN_OR_RETURN(std::vector<store::MotionRow> existing, db->ListMotions());
  if (!existing.empty()) return OkStatus();
  std::vector<store::MotionRow> motions;
  for (int m = 0; m < lib.motions_size(); ++m) {
    motions.push_back({m, lib.motions(m).name(), lib.motions(m).source(), lib.motions(m).fps(), lib.motions(m).num_frames()});
  }
  RGMT_RETURN_IF_ERROR(db->UpsertMotions(motions));
  std::vector<store::ClipRow> clips;
  for (size_t i = 0; i < all.size(); ++i) {
    store::ClipRow r;
    r.id = static_cast<int64_t>(i);
    r.motion_id = all[i].motion;
    r.clip_index = all[i].clip;
    r.start_frame = all[i].start_frame;
    r.frames = all[i].num_frames;
    clips.push_back(r);
  }
  return db->UpsertClips(clips);
}

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

}  // namespace

std::string CheckpointPath(const std::string& run_dir, int64_t update) {
  char name[64];
  std::snprintf(name, sizeof(name), "ckpt_%06lld.rgmtw", static_cast<long long>(update));
  return run_dir + "/checkpoints/" + name;
}

std::string LatestCheckpointPath(const std::string& run_dir) { return run_dir + "/checkpoints/latest.rgmtw"; }

Status TrainInProcess(const TrainOptions& options) {
  const config::RunConfig& cfg = options.config;
  const std::string& dir = options.run_dir;
  RGMT_RETURN_IF_ERROR(MakeDirs(dir + "/checkpoints"));
  std::string cfg_text;
  google::protobuf::TextFormat::PrintToString(cfg, &cfg_text);
  RGMT_RETURN_IF_ERROR(WriteFileAtomic(dir + "/config.textproto", cfg_text));

  RGMT_ASSIGN_OR_RETURN(motion::MotionLibrary lib_value, motion::LoadConfiguredLibrary(cfg.motions()));
  auto library = std::make_shared<const motion::MotionLibrary>(std::move(lib_value));
  const std::vector<motion::ClipRef> all = motion::AllClips(*library);
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<store::RunDb> db, store::RunDb::Open(dir + "/run.db", store::Mode::kReadWrite));
  RGMT_RETURN_IF_ERROR(db->UpsertRun({cfg.run_id(), Now(), cfg_text, static_cast<int>(cfg.stage()),
                                      config::Variant_Name(cfg.variant())}));
  RGMT_RETURN_IF_ERROR(RecordLibrary(*library, all, db.get()));

  RGMT_ASSIGN_OR_RETURN(learner::VariantSettings settings, learner::SettingsForVariant(cfg.variant(), cfg.pace()));
  if (settings.init_from_base && options.from_checkpoint.empty() && !options.resume) {
    return InvalidArgumentError(std::string("variant ") + config::Variant_Name(cfg.variant()) +
                                " starts from pi_base: give --from CKPT (a Stage I checkpoint)");
  }
  RGMT_ASSIGN_OR_RETURN(std::vector<motion::ClipRef> acq_clips, ClipsOfSet(settings.acquisition_set, all, db.get()));
  RGMT_ASSIGN_OR_RETURN(std::vector<motion::ClipRef> con_clips, ClipsOfSet(settings.consolidation_set, all, db.get()));

  // Actors: one worker per actor, each with envs_per_actor envs split by xi.
  const int hw = std::max(1u, std::thread::hardware_concurrency());
  const int workers = cfg.runtime().num_actors() > 0 ? cfg.runtime().num_actors() : hw;
  const int per = cfg.runtime().envs_per_actor();
  const learner::EnvSplit split = learner::SplitEnvs(per, settings.acquisition_fraction);
  if (split.acquisition > 0 && acq_clips.empty()) return FailedPreconditionError("no acquisition clips");
  nn::PolicyIo io;
  io.history_length = cfg.env().observation().history_length();
  io.ref_tokens = 2 * cfg.env().observation().ref_half_window() + 1;
  env::ObsLayout layout{io.history_length, cfg.env().observation().ref_half_window()};

  learner::LearnerOptions lo;
  lo.config = cfg;
  lo.io = io;
  lo.critic_dim = layout.critic_dim();
  lo.num_envs = workers * per;
  lo.inspect_update = options.inspect_update;
  lo.inspect_path = dir + "/inspect_" + std::to_string(options.inspect_update) + ".json";
  std::unique_ptr<sim::BinSampler> sampler;
  if (!acq_clips.empty()) {
    std::vector<int> frames;
    for (const motion::ClipRef& c : acq_clips) frames.push_back(c.num_frames);
    const double fps = 1.0 / (cfg.env().control().physics_dt_s() * cfg.env().control().decimation());
    sampler = std::make_unique<sim::BinSampler>(sim::BinLayout(frames, fps, cfg.sampling().bin_duration_s()),
                                                sim::SamplingOptions::FromConfig(cfg.sampling()));
    lo.num_acquisition_bins = sampler->layout().num_bins();
  }
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<learner::PpoLearner> learner, learner::PpoLearner::Create(lo));

  // Starting point: resume, Stage II base, or fresh.
  const std::string latest = LatestCheckpointPath(dir);
  if (options.resume && std::filesystem::exists(latest)) {
    RGMT_ASSIGN_OR_RETURN(nn::WeightsFile ckpt, nn::ReadWeightsFile(latest));
    RGMT_RETURN_IF_ERROR(learner->Restore(ckpt, latest));
    if (const nn::WeightsBlock* ema = ckpt.FindBlock("sampler.ema"); ema != nullptr && sampler) {
      if (ema->data.size() != sampler->layout().num_bins()) {
        return InvalidArgumentError(latest + ": sampler table has " + std::to_string(ema->data.size()) +
                                    " bins, this run has " + std::to_string(sampler->layout().num_bins()));
      }
      sampler->SetEma(std::vector<double>(ema->data.data(), ema->data.data() + ema->data.size()));
    }
    RGMT_LOG(INFO) << "resumed from " << latest << " at update " << learner->version();
  } else if (!options.from_checkpoint.empty()) {
    RGMT_ASSIGN_OR_RETURN(nn::WeightsFile base, nn::ReadWeightsFile(options.from_checkpoint));
    RGMT_RETURN_IF_ERROR(learner->InitFromBase(base, options.from_checkpoint));
    RGMT_LOG(INFO) << "initialised from pi_base " << options.from_checkpoint;
  } else if (options.resume) {
    RGMT_LOG(INFO) << "no checkpoint in " << dir << ": starting fresh";
  }

  std::vector<std::unique_ptr<actor::RolloutWorker>> pool;
  for (int w = 0; w < workers; ++w) {
    actor::WorkerOptions wo;
    wo.env.env = cfg.env();
    wo.env.sampling = cfg.sampling();
    wo.env.num_envs = per;
    wo.env.num_consolidation = split.consolidation;
    // Reseeded per resume point so a resumed run does not replay the first rollouts.
    wo.env.seed = cfg.seed() + 1000003ULL * static_cast<uint64_t>(learner->version());
    wo.env.first_env_index = static_cast<int64_t>(w) * per;
    wo.horizon = cfg.ppo().horizon();
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<actor::RolloutWorker> worker,
                          actor::RolloutWorker::Create(wo, library, acq_clips, con_clips, learner->policy()));
    pool.push_back(std::move(worker));
  }

  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<metrics_log::MetricsLogger> logger,
                        metrics_log::MetricsLogger::Create({dir, true, true, false}));
  const int64_t total = options.iterations >= 0 ? learner->version() + options.iterations : cfg.ppo().max_iterations();
  std::vector<actor::Trajectory> traj(workers);
  Eigen::MatrixXf last_critic(lo.critic_dim, lo.num_envs);
  RGMT_LOG(INFO) << "training " << config::Variant_Name(cfg.variant()) << ": " << workers << " actor(s) x " << per
                 << " envs (" << split.acquisition << " acquisition, " << split.consolidation << " consolidation each), "
                 << acq_clips.size() << " acquisition / " << con_clips.size() << " consolidation clips, "
                 << learner->policy().num_params() << " actor parameters, updates " << learner->version() << " -> "
                 << total;

  // Database ids of the acquisition clips, for the bins table.
  std::vector<int64_t> acq_clip_ids;
  for (const motion::ClipRef& c : acq_clips) {
    for (size_t i = 0; i < all.size(); ++i) {
      if (all[i].motion == c.motion && all[i].clip == c.clip) acq_clip_ids.push_back(static_cast<int64_t>(i));
    }
  }
  // Episodes started / failed per acquisition bin, for the bins table.
  std::vector<int64_t> bin_visits(sampler ? sampler->layout().num_bins() : 0, 0), bin_failures(bin_visits.size(), 0);
  auto write_bins = [&]() -> Status {
    if (!sampler) return OkStatus();
    std::vector<store::BinRow> bins;
    const sim::BinLayout& l = sampler->layout();
    const double now = Now();
    for (int b = 0; b < l.num_bins(); ++b) {
      store::BinRow r;
      r.clip_id = acq_clip_ids[l.bin_clip(b)];
      r.bin_index = b - l.first_bin(l.bin_clip(b));
      r.global_bin = b;
      r.role = "acquisition";
      r.ema = sampler->ema()[b];
      r.probability = sampler->probabilities()[b];
      r.visits = bin_visits[b];
      r.failures = bin_failures[b];
      r.updated = now;
      bins.push_back(r);
    }
    return db->UpsertBins(bins);
  };
  // During training (Sec. "Acquisition and Retention Training Dynamics"): every
  // eval.every_updates, the current policy on a fixed sample of clips. Generalist = the
  // mastered set (Stage I: the whole library), specialist = the challenging set (Stage II).
  auto sample_clips = [&](const std::vector<motion::ClipRef>& from) {
    std::vector<motion::ClipRef> out;
    const size_t k = std::min<size_t>(from.size(), static_cast<size_t>(cfg.eval().clips_per_set()));
    for (size_t i = 0; i < k; ++i) out.push_back(from[i * from.size() / std::max<size_t>(k, 1)]);
    return out;
  };
  const bool stage2 = settings.init_from_base;
  const std::vector<motion::ClipRef> generalist_clips = sample_clips(stage2 ? con_clips : acq_clips);
  const std::vector<motion::ClipRef> specialist_clips = stage2 ? sample_clips(acq_clips) : std::vector<motion::ClipRef>{};
  struct EvalPoint {
    double success = std::nan(""), mpjpe = std::nan("");
  };
  auto evaluate = [&](const std::vector<motion::ClipRef>& clips) -> StatusOr<EvalPoint> {
    EvalPoint p;
    if (clips.empty()) return p;
    EvalOptions eo;
    eo.env = cfg.env();
    eo.env.mutable_termination()->set_root_height_threshold_m(cfg.eval().failure_height_threshold_m());
    eo.randomize = cfg.eval().randomization();
    eo.seeds = {cfg.seed()};
    RGMT_ASSIGN_OR_RETURN(std::vector<RolloutResult> rs, EvaluateClips(learner->policy(), library, clips, eo));
    std::vector<metrics::RolloutMetrics> m;
    for (const RolloutResult& r : rs) m.push_back(r.metrics);
    const metrics::Summary sum = metrics::Summarize(m);
    p.success = sum.success_rate / 100.0;
    p.mpjpe = sum.mpjpe_mm;
    return p;
  };

  auto write_checkpoint = [&]() -> Status {
    RGMT_RETURN_IF_ERROR(write_bins());
    nn::WeightsFile ckpt = learner->Checkpoint();
    if (sampler) {
      nn::WeightsBlock ema;
      ema.name = "sampler.ema";
      ema.data = Eigen::Map<const Eigen::VectorXd>(sampler->ema().data(), static_cast<Eigen::Index>(sampler->ema().size())).cast<float>();
      ckpt.blocks.push_back(std::move(ema));
    }
    RGMT_RETURN_IF_ERROR(nn::WriteWeightsFile(CheckpointPath(dir, learner->version()), ckpt));
    return nn::WriteWeightsFile(latest, ckpt);
  };

  while (learner->version() < total) {
    if (options.stop != nullptr && options.stop->load()) break;
    const auto t0 = Clock::now();
    // Sync weights and the sampling table, then collect on all workers at once.
    std::vector<double> probs = sampler ? sampler->probabilities() : std::vector<double>{1.0};
    for (auto& w : pool) {
      w->SetWeights(learner->policy().params(), learner->version());
      if (sampler && w->env().num_envs() > split.consolidation) w->env().acquisition_sampler().SetProbabilities(probs);
    }
    std::vector<std::thread> threads;
    for (int w = 0; w < workers; ++w) threads.emplace_back([&, w] { pool[w]->Collect(&traj[w]); });
    for (std::thread& t : threads) t.join();
    const auto t1 = Clock::now();

    // Into the learner's storage; episodes to the sampler (the coordinator's job).
    learner::RolloutStorage& storage = learner->storage();
    storage.Clear();
    double ep_len = 0, ep_ret = 0, succ = 0, ended = 0, acq_reward = 0;
    int64_t acq_steps = 0;
    std::array<double, env::kNumRewardTerms> terms{};
    int64_t term_count = 0;
    for (int w = 0; w < workers; ++w) {
      const actor::Trajectory& tr = traj[w];
      const int E = tr.num_envs;
      std::vector<int64_t> versions(static_cast<size_t>(E), tr.policy_version);
      const Eigen::VectorXf zeros = Eigen::VectorXf::Zero(E);
      for (int t = 0; t < tr.horizon; ++t) {
        const Eigen::Index c0 = static_cast<Eigen::Index>(t) * E;
        const size_t o = static_cast<size_t>(c0);
        learner::StepBatch b{tr.actor_obs.middleCols(c0, E),
                             tr.critic_obs.middleCols(c0, E),
                             tr.actions.middleCols(c0, E),
                             tr.mean.middleCols(c0, E),
                             tr.std.middleCols(c0, E),
                             tr.log_prob.segment(c0, E),
                             zeros,
                             tr.reward.segment(c0, E),
                             {tr.failure.data() + o, static_cast<size_t>(E)},
                             {tr.timeout.data() + o, static_cast<size_t>(E)},
                             {tr.diverged.data() + o, static_cast<size_t>(E)},
                             {tr.role.data() + o, static_cast<size_t>(E)},
                             {tr.clip.data() + o, static_cast<size_t>(E)},
                             {tr.bin.data() + o, static_cast<size_t>(E)},
                             versions};
        storage.AddEnvs(t, w * per, b);
        for (int e = 0; e < E; ++e) {
          if (tr.role[o + e] == static_cast<uint8_t>(env::Role::kAcquisition)) {
            acq_reward += tr.reward[c0 + e];
            ++acq_steps;
          }
        }
      }
      last_critic.middleCols(static_cast<Eigen::Index>(w) * per, E) = tr.last_critic_obs;
      for (const env::EpisodeStats& e : tr.episodes) {
        if (e.role == env::Role::kAcquisition && sampler) {
          sampler->RecordEpisode(e.start_bin, e.end_bin, e.failed);
          ++bin_visits[e.start_bin];
          if (e.failed) ++bin_failures[e.end_bin];
        }
        if (e.role != env::Role::kAcquisition) continue;
        ep_len += e.length;
        ep_ret += e.return_sum;
        succ += e.timed_out ? 1 : 0;
        ended += 1;
      }
      for (int k = 0; k < env::kNumRewardTerms; ++k) terms[k] += tr.term_sum[k];
      term_count += tr.term_count;
    }
    const learner::UpdateStats st = learner->Update(last_critic, probs);
    const auto t2 = Clock::now();
    const double collect_s = std::chrono::duration<double>(t1 - t0).count();
    const double update_s = std::chrono::duration<double>(t2 - t1).count();
    const int64_t samples = static_cast<int64_t>(lo.num_envs) * cfg.ppo().horizon();
    const double sps = samples / std::max(1e-9, collect_s + update_s);
    const double nan = std::nan("");
    const double mean_len = ended ? ep_len / ended : nan, mean_ret = ended ? ep_ret / ended : nan;
    const double success = ended ? succ / ended : nan;

    logger->Log("episode/length", mean_len);
    logger->Log("episode/return", mean_ret);
    logger->Log("episode/success_rate", success);
    logger->Log("episode/count", ended);
    logger->Log("train/reward_per_step", acq_steps ? acq_reward / acq_steps : nan);
    for (int k = 0; k < env::kNumRewardTerms; ++k) {
      logger->Log(std::string("reward/") + env::RewardTermName(k), term_count ? terms[k] / term_count : nan);
    }
    logger->Log("loss/policy", st.policy_loss);
    logger->Log("loss/value", st.value_loss);
    logger->Log("loss/entropy", st.entropy);
    logger->Log("loss/l_con", st.l_con);
    logger->Log("ppo/kl", st.kl);
    logger->Log("ppo/learning_rate", st.learning_rate);
    logger->Log("ppo/clip_fraction", st.clip_fraction);
    logger->Log("ppo/explained_variance", st.explained_variance);
    logger->Log("ppo/grad_norm", st.grad_norm);
    logger->Log("ppo/action_std", st.action_std);
    logger->Log("pace/rho", st.rho);
    logger->Log("pace/rho_bar", st.rho_bar);
    logger->Log("pace/lambda_con", st.lambda_con);
    logger->Log("samples/acquisition", static_cast<double>(st.acquisition_samples));
    logger->Log("samples/consolidation", static_cast<double>(st.consolidation_samples));
    logger->Log("samples/valid_acquisition", static_cast<double>(st.valid_acquisition));
    logger->Log("samples/valid_consolidation", static_cast<double>(st.valid_consolidation));
    logger->Log("star/pool", static_cast<double>(st.star_pool));
    logger->Log("perf/samples_per_s", sps);
    logger->Log("perf/collect_s", collect_s);
    logger->Log("perf/update_s", update_s);
    EvalPoint gen, spec;
    const int every = cfg.eval().every_updates();
    if (every > 0 && st.update % every == 0) {
      RGMT_ASSIGN_OR_RETURN(gen, evaluate(generalist_clips));
      RGMT_ASSIGN_OR_RETURN(spec, evaluate(specialist_clips));
    }
    logger->Log("eval/generalist_success", gen.success);
    logger->Log("eval/generalist_mpjpe_mm", gen.mpjpe);
    logger->Log("eval/specialist_success", spec.success);
    logger->Log("eval/specialist_mpjpe_mm", spec.mpjpe);
    RGMT_RETURN_IF_ERROR(logger->Commit(st.update));

    store::IterationRow row;
    row.iteration = st.update;
    row.wall_time = Now();
    row.samples = samples;
    row.samples_per_s = sps;
    row.policy_loss = st.policy_loss;
    row.value_loss = st.value_loss;
    row.entropy = st.entropy;
    row.kl = st.kl;
    row.lr = st.learning_rate;
    row.clip_fraction = st.clip_fraction;
    row.explained_variance = st.explained_variance;
    if (ended) {
      row.mean_episode_length = mean_len;
      row.mean_return = mean_ret;
      row.success_rate = success;
    }
    row.rho = st.rho;
    row.rho_bar = st.rho_bar;
    row.lambda_con = st.lambda_con;
    row.l_con = st.l_con;
    row.acquisition_samples = st.acquisition_samples;
    row.consolidation_samples = st.consolidation_samples;
    if (!std::isnan(gen.success)) {
      row.generalist_success = gen.success;
      row.generalist_mpjpe = gen.mpjpe;
    }
    if (!std::isnan(spec.success)) {
      row.specialist_success = spec.success;
      row.specialist_mpjpe = spec.mpjpe;
    }
    RGMT_RETURN_IF_ERROR(db->UpsertIteration(row));

    if (options.progress) {
      options.progress("update " + std::to_string(st.update) + "/" + std::to_string(total) + " | " +
                       Fmt("%.0f", sps) + " samples/s | ep_len " + Fmt("%.1f", mean_len) + " | return " +
                       Fmt("%.3f", mean_ret) + " | success " + Fmt("%.2f", success) + " | rho_bar " +
                       Fmt("%.3f", st.rho_bar) + " | lambda " + Fmt("%.2f", st.lambda_con) + " | kl " +
                       Fmt("%.4f", st.kl) + " | lr " + Fmt("%.1e", st.learning_rate));
    }
    if (st.update % cfg.runtime().checkpoint_every() == 0) RGMT_RETURN_IF_ERROR(write_checkpoint());
  }
  RGMT_RETURN_IF_ERROR(write_checkpoint());
  return logger->Close();
}

}  // namespace rgmt::deploy
