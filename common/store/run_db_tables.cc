// RunDb's typed reads and writes, one block per table. Every value is bound (?1, ?2, ...);
// statements are prepared once and cached by RunDb::Prepare.
#include <string>
#include <utility>

#include "common/store/run_db.h"
#include "common/store/sqlite_util.h"

namespace rgmt::store {
namespace {

using internal::Stmt;

// Steps `stmt` to the end, decoding each row with `read(stmt, row)`.
template <typename Row, typename Read>
StatusOr<std::vector<Row>> Collect(Stmt& stmt, Read read) {
  std::vector<Row> rows;
  while (true) {
    RGMT_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
    if (!has_row) return rows;
    Row row;
    RGMT_RETURN_IF_ERROR(read(stmt, row));
    rows.push_back(std::move(row));
  }
}

// A value the schema's CHECK should have kept out: the file was edited or is damaged.
Status BadValue(const std::string& file, std::string_view where, const Status& status) {
  return DataLossError(file + ": " + std::string(where) + ": " + status.message());
}

// ---- runs -------------------------------------------------------------------------------

constexpr char kUpsertRun[] =
    "INSERT OR REPLACE INTO runs (run_id, created, config, stage, variant) "
    "VALUES (?1, ?2, ?3, ?4, ?5)";
constexpr char kListRuns[] =
    "SELECT run_id, created, config, stage, variant FROM runs ORDER BY created, run_id";

Status ReadRun(Stmt& s, RunRow& r) {
  r.run_id = s.Text(0);
  r.created = s.Double(1);
  r.config = s.Text(2);
  r.stage = static_cast<int>(s.Int(3));
  r.variant = s.Text(4);
  return OkStatus();
}

// ---- motions ----------------------------------------------------------------------------

constexpr char kUpsertMotion[] =
    "INSERT INTO motions (id, name, source, fps, frames) VALUES (?1, ?2, ?3, ?4, ?5) "
    "ON CONFLICT (id) DO UPDATE SET name = excluded.name, source = excluded.source, "
    "fps = excluded.fps, frames = excluded.frames";
constexpr char kListMotions[] = "SELECT id, name, source, fps, frames FROM motions ORDER BY id";

Status ReadMotion(Stmt& s, MotionRow& r) {
  r.id = s.Int(0);
  r.name = s.Text(1);
  r.source = s.Text(2);
  r.fps = s.Double(3);
  r.frames = s.Int(4);
  return OkStatus();
}

// ---- clips ------------------------------------------------------------------------------

constexpr char kUpsertClip[] =
    "INSERT INTO clips (id, motion_id, clip_index, start_frame, frames, clip_set, "
    "completion_rate, evaluated_policy_version, role) "
    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9) "
    "ON CONFLICT (id) DO UPDATE SET motion_id = excluded.motion_id, "
    "clip_index = excluded.clip_index, start_frame = excluded.start_frame, "
    "frames = excluded.frames, clip_set = excluded.clip_set, "
    "completion_rate = excluded.completion_rate, "
    "evaluated_policy_version = excluded.evaluated_policy_version, role = excluded.role";
constexpr char kListClips[] =
    "SELECT id, motion_id, clip_index, start_frame, frames, clip_set, completion_rate, "
    "evaluated_policy_version, role FROM clips ORDER BY id";
constexpr char kListClipsInSet[] =
    "SELECT id, motion_id, clip_index, start_frame, frames, clip_set, completion_rate, "
    "evaluated_policy_version, role FROM clips WHERE clip_set = ?1 ORDER BY id";

Status ReadClip(const std::string& file, Stmt& s, ClipRow& r) {
  r.id = s.Int(0);
  r.motion_id = s.Int(1);
  r.clip_index = static_cast<int>(s.Int(2));
  r.start_frame = s.Int(3);
  r.frames = s.Int(4);
  StatusOr<ClipSet> set = ParseClipSet(s.Text(5));
  if (!set.ok()) return BadValue(file, "clips id " + std::to_string(r.id), set.status());
  r.set = *set;
  r.completion_rate = s.OptDouble(6);
  r.evaluated_policy_version = s.OptInt(7);
  r.role = s.Text(8);
  return OkStatus();
}

// ---- bins -------------------------------------------------------------------------------

constexpr char kUpsertBin[] =
    "INSERT OR REPLACE INTO bins (clip_id, bin_index, global_bin, role, ema, visits, "
    "failures, probability, updated) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)";
constexpr char kListBins[] =
    "SELECT clip_id, bin_index, global_bin, role, ema, visits, failures, probability, "
    "updated FROM bins ORDER BY role, global_bin, clip_id, bin_index";
constexpr char kListBinsOfRole[] =
    "SELECT clip_id, bin_index, global_bin, role, ema, visits, failures, probability, "
    "updated FROM bins WHERE role = ?1 ORDER BY global_bin, clip_id, bin_index";

Status ReadBin(Stmt& s, BinRow& r) {
  r.clip_id = s.Int(0);
  r.bin_index = static_cast<int>(s.Int(1));
  r.global_bin = s.Int(2);
  r.role = s.Text(3);
  r.ema = s.Double(4);
  r.visits = s.Int(5);
  r.failures = s.Int(6);
  r.probability = s.Double(7);
  r.updated = s.Double(8);
  return OkStatus();
}

// ---- actors -----------------------------------------------------------------------------

constexpr char kUpsertActor[] =
    "INSERT OR REPLACE INTO actors (actor_id, host, pid, role_summary, envs, first_seen, "
    "last_heartbeat, state, policy_version) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)";
constexpr char kListActors[] =
    "SELECT actor_id, host, pid, role_summary, envs, first_seen, last_heartbeat, state, "
    "policy_version FROM actors ORDER BY actor_id";

// ---- iterations -------------------------------------------------------------------------

constexpr char kUpsertIteration[] =
    "INSERT OR REPLACE INTO iterations (iteration, wall_time, samples, samples_per_s, "
    "policy_loss, value_loss, entropy, kl, lr, clip_fraction, explained_variance, "
    "mean_episode_length, mean_return, success_rate, rho, rho_bar, lambda_con, l_con, "
    "acquisition_samples, consolidation_samples, generalist_success, specialist_success, "
    "generalist_mpjpe, specialist_mpjpe) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, "
    "?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, ?23, ?24)";
constexpr char kListIterations[] =
    "SELECT iteration, wall_time, samples, samples_per_s, policy_loss, value_loss, entropy, "
    "kl, lr, clip_fraction, explained_variance, mean_episode_length, mean_return, "
    "success_rate, rho, rho_bar, lambda_con, l_con, acquisition_samples, "
    "consolidation_samples, generalist_success, specialist_success, generalist_mpjpe, "
    "specialist_mpjpe FROM iterations WHERE iteration >= ?1 ORDER BY iteration LIMIT ?2";
constexpr char kLastIteration[] =
    "SELECT iteration, wall_time, samples, samples_per_s, policy_loss, value_loss, entropy, "
    "kl, lr, clip_fraction, explained_variance, mean_episode_length, mean_return, "
    "success_rate, rho, rho_bar, lambda_con, l_con, acquisition_samples, "
    "consolidation_samples, generalist_success, specialist_success, generalist_mpjpe, "
    "specialist_mpjpe FROM iterations ORDER BY iteration DESC LIMIT 1";

Status ReadIteration(Stmt& s, IterationRow& r) {
  int c = 0;
  r.iteration = s.Int(c++);
  r.wall_time = s.Double(c++);
  r.samples = s.Int(c++);
  for (double* field : {&r.samples_per_s, &r.policy_loss, &r.value_loss, &r.entropy, &r.kl, &r.lr,
                        &r.clip_fraction, &r.explained_variance}) {
    *field = s.Double(c++);
  }
  for (std::optional<double>* field : {&r.mean_episode_length, &r.mean_return, &r.success_rate,
                                       &r.rho, &r.rho_bar, &r.lambda_con, &r.l_con}) {
    *field = s.OptDouble(c++);
  }
  r.acquisition_samples = s.OptInt(c++);
  r.consolidation_samples = s.OptInt(c++);
  for (std::optional<double>* field :
       {&r.generalist_success, &r.specialist_success, &r.generalist_mpjpe, &r.specialist_mpjpe}) {
    *field = s.OptDouble(c++);
  }
  return OkStatus();
}

void BindIteration(Stmt& s, const IterationRow& r) {
  s.BindInt(r.iteration).BindDouble(r.wall_time).BindInt(r.samples);
  for (double value : {r.samples_per_s, r.policy_loss, r.value_loss, r.entropy, r.kl, r.lr,
                       r.clip_fraction, r.explained_variance}) {
    s.BindDouble(value);
  }
  for (const auto& value : {r.mean_episode_length, r.mean_return, r.success_rate, r.rho, r.rho_bar,
                            r.lambda_con, r.l_con}) {
    s.BindDouble(value);
  }
  s.BindInt(r.acquisition_samples).BindInt(r.consolidation_samples);
  for (const auto& value :
       {r.generalist_success, r.specialist_success, r.generalist_mpjpe, r.specialist_mpjpe}) {
    s.BindDouble(value);
  }
}

}  // namespace

Status RunDb::UpsertRun(const RunRow& run) {
  RGMT_RETURN_IF_ERROR(CheckWritable("INSERT INTO runs"));
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("INSERT INTO runs", kUpsertRun));
  s.BindText(run.run_id).BindDouble(run.created).BindText(run.config).BindInt(run.stage);
  s.BindText(run.variant);
  return s.Run();
}

StatusOr<std::vector<RunRow>> RunDb::ListRuns() {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM runs", kListRuns));
  return Collect<RunRow>(s, ReadRun);
}

Status RunDb::UpsertMotions(const std::vector<MotionRow>& motions) {
  RGMT_RETURN_IF_ERROR(CheckWritable("INSERT INTO motions"));
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("INSERT INTO motions", kUpsertMotion));
  return WriteBatch("INSERT INTO motions", motions.size(), [&](size_t i) {
    const MotionRow& m = motions[i];
    s.Reset();
    s.BindInt(m.id).BindText(m.name).BindText(m.source).BindDouble(m.fps).BindInt(m.frames);
    return s.Run();
  });
}

StatusOr<std::vector<MotionRow>> RunDb::ListMotions() {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM motions", kListMotions));
  return Collect<MotionRow>(s, ReadMotion);
}

Status RunDb::UpsertClips(const std::vector<ClipRow>& clips) {
  RGMT_RETURN_IF_ERROR(CheckWritable("INSERT INTO clips"));
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("INSERT INTO clips", kUpsertClip));
  return WriteBatch("INSERT INTO clips", clips.size(), [&](size_t i) {
    const ClipRow& c = clips[i];
    s.Reset();
    s.BindInt(c.id).BindInt(c.motion_id).BindInt(c.clip_index).BindInt(c.start_frame);
    s.BindInt(c.frames).BindText(ClipSetName(c.set)).BindDouble(c.completion_rate);
    s.BindInt(c.evaluated_policy_version).BindText(c.role);
    return s.Run();
  });
}

StatusOr<std::vector<ClipRow>> RunDb::ListClips() {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM clips", kListClips));
  return Collect<ClipRow>(s, [this](Stmt& st, ClipRow& r) { return ReadClip(path_, st, r); });
}

StatusOr<std::vector<ClipRow>> RunDb::ListClips(ClipSet set) {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM clips", kListClipsInSet));
  s.BindText(ClipSetName(set));
  return Collect<ClipRow>(s, [this](Stmt& st, ClipRow& r) { return ReadClip(path_, st, r); });
}

Status RunDb::UpsertBins(const std::vector<BinRow>& bins) {
  RGMT_RETURN_IF_ERROR(CheckWritable("INSERT INTO bins"));
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("INSERT INTO bins", kUpsertBin));
  return WriteBatch("INSERT INTO bins", bins.size(), [&](size_t i) {
    const BinRow& b = bins[i];
    s.Reset();
    s.BindInt(b.clip_id).BindInt(b.bin_index).BindInt(b.global_bin).BindText(b.role);
    s.BindDouble(b.ema).BindInt(b.visits).BindInt(b.failures).BindDouble(b.probability);
    s.BindDouble(b.updated);
    return s.Run();
  });
}

StatusOr<std::vector<BinRow>> RunDb::ListBins() {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM bins", kListBins));
  return Collect<BinRow>(s, ReadBin);
}

StatusOr<std::vector<BinRow>> RunDb::ListBins(std::string_view role) {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM bins", kListBinsOfRole));
  s.BindText(role);
  return Collect<BinRow>(s, ReadBin);
}

Status RunDb::UpsertActor(const ActorRow& actor) { return UpsertActors({actor}); }

Status RunDb::UpsertActors(const std::vector<ActorRow>& actors) {
  RGMT_RETURN_IF_ERROR(CheckWritable("INSERT INTO actors"));
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("INSERT INTO actors", kUpsertActor));
  return WriteBatch("INSERT INTO actors", actors.size(), [&](size_t i) {
    const ActorRow& a = actors[i];
    s.Reset();
    s.BindText(a.actor_id).BindText(a.host).BindInt(a.pid).BindText(a.role_summary);
    s.BindInt(a.envs).BindDouble(a.first_seen).BindDouble(a.last_heartbeat);
    s.BindText(ActorStateName(a.state)).BindInt(a.policy_version);
    return s.Run();
  });
}

StatusOr<std::vector<ActorRow>> RunDb::ListActors() {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM actors", kListActors));
  return Collect<ActorRow>(s, [this](Stmt& st, ActorRow& r) -> Status {
    r.actor_id = st.Text(0);
    r.host = st.Text(1);
    r.pid = st.Int(2);
    r.role_summary = st.Text(3);
    r.envs = static_cast<int>(st.Int(4));
    r.first_seen = st.Double(5);
    r.last_heartbeat = st.Double(6);
    StatusOr<ActorState> state = ParseActorState(st.Text(7));
    if (!state.ok()) return BadValue(path_, "actors actor_id " + r.actor_id, state.status());
    r.state = *state;
    r.policy_version = st.Int(8);
    return OkStatus();
  });
}

Status RunDb::UpsertIteration(const IterationRow& iteration) {
  RGMT_RETURN_IF_ERROR(CheckWritable("INSERT INTO iterations"));
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("INSERT INTO iterations", kUpsertIteration));
  BindIteration(s, iteration);
  return s.Run();
}

StatusOr<std::vector<IterationRow>> RunDb::ListIterations(int64_t from, int64_t limit) {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM iterations", kListIterations));
  s.BindInt(from).BindInt(limit < 0 ? int64_t{-1} : limit);
  return Collect<IterationRow>(s, ReadIteration);
}

StatusOr<std::optional<IterationRow>> RunDb::LastIteration() {
  RGMT_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT FROM iterations", kLastIteration));
  RGMT_ASSIGN_OR_RETURN(std::vector<IterationRow> rows, Collect<IterationRow>(s, ReadIteration));
  if (rows.empty()) return std::optional<IterationRow>();
  return std::optional<IterationRow>(std::move(rows.front()));
}

}  // namespace rgmt::store
