// `rgmt stats bins|clips|actors|iterations --db RUN/run.db`: read-only queries of a run's
// database, safe while the run is live (SQLite WAL, read-only handle).
#include <iostream>
#include <map>

#include "common/store/format.h"
#include "common/store/run_db.h"
#include "common/util/flags.h"
#include "deploy/cli/commands.h"

namespace rgmt::deploy {
namespace {

using store::NumberCell;

StatusOr<store::Table> BinsTable(store::RunDb* db, const std::string& role) {
  RGMT_ASSIGN_OR_RETURN(std::vector<store::BinRow> bins,
                        role.empty() ? db->ListBins() : db->ListBins(role));
  RGMT_ASSIGN_OR_RETURN(std::vector<store::ClipRow> clips, db->ListClips());
  RGMT_ASSIGN_OR_RETURN(std::vector<store::MotionRow> motions, db->ListMotions());
  std::map<int64_t, std::string> motion_name;
  for (const auto& m : motions) motion_name[m.id] = m.name;
  std::map<int64_t, std::pair<std::string, int>> clip_of;
  for (const auto& c : clips) clip_of[c.id] = {motion_name[c.motion_id], c.clip_index};
  store::Table t;
  t.columns = {"role", "global_bin",  "motion", "clip",    "bin",
               "ema",  "probability", "visits", "failures"};
  t.kinds = {store::ColumnKind::kText,   store::ColumnKind::kNumber, store::ColumnKind::kText,
             store::ColumnKind::kNumber, store::ColumnKind::kNumber, store::ColumnKind::kNumber,
             store::ColumnKind::kNumber, store::ColumnKind::kNumber, store::ColumnKind::kNumber};
  for (const auto& b : bins) {
    const auto& [motion, clip] = clip_of[b.clip_id];
    t.rows.push_back({b.role, NumberCell(b.global_bin), motion, NumberCell(clip),
                      NumberCell(b.bin_index), NumberCell(b.ema), NumberCell(b.probability),
                      NumberCell(b.visits), NumberCell(b.failures)});
  }
  return t;
}

StatusOr<store::Table> ClipsTable(store::RunDb* db) {
  RGMT_ASSIGN_OR_RETURN(std::vector<store::ClipRow> clips, db->ListClips());
  RGMT_ASSIGN_OR_RETURN(std::vector<store::MotionRow> motions, db->ListMotions());
  std::map<int64_t, store::MotionRow> by_id;
  for (const auto& m : motions) by_id[m.id] = m;
  store::Table t;
  t.columns = {"id",     "motion", "source",     "clip",          "start",
               "frames", "set",    "completion", "policy_version"};
  t.kinds = {store::ColumnKind::kNumber, store::ColumnKind::kText,   store::ColumnKind::kText,
             store::ColumnKind::kNumber, store::ColumnKind::kNumber, store::ColumnKind::kNumber,
             store::ColumnKind::kText,   store::ColumnKind::kNumber, store::ColumnKind::kNumber};
  for (const auto& c : clips) {
    const store::MotionRow& m = by_id[c.motion_id];
    t.rows.push_back({NumberCell(c.id), m.name, m.source, NumberCell(c.clip_index),
                      NumberCell(c.start_frame), NumberCell(c.frames), store::ClipSetName(c.set),
                      NumberCell(c.completion_rate), NumberCell(c.evaluated_policy_version)});
  }
  return t;
}

StatusOr<store::Table> ActorsTable(store::RunDb* db) {
  RGMT_ASSIGN_OR_RETURN(std::vector<store::ActorRow> actors, db->ListActors());
  store::Table t;
  t.columns = {"actor", "host",           "pid",           "envs", "roles",
               "state", "last_heartbeat", "policy_version"};
  t.kinds = {store::ColumnKind::kText,   store::ColumnKind::kText,  store::ColumnKind::kNumber,
             store::ColumnKind::kNumber, store::ColumnKind::kText,  store::ColumnKind::kText,
             store::ColumnKind::kNumber, store::ColumnKind::kNumber};
  for (const auto& a : actors) {
    t.rows.push_back({a.actor_id, a.host, NumberCell(a.pid), NumberCell(a.envs), a.role_summary,
                      store::ActorStateName(a.state), NumberCell(a.last_heartbeat, 3),
                      NumberCell(a.policy_version)});
  }
  return t;
}

StatusOr<store::Table> IterationsTable(store::RunDb* db, int64_t from, int64_t limit) {
  RGMT_ASSIGN_OR_RETURN(std::vector<store::IterationRow> its, db->ListIterations(from, limit));
  store::Table t;
  t.columns = {"iteration", "samples_per_s",  "policy_loss", "value_loss", "entropy", "kl",
               "lr",        "episode_length", "return",      "success",    "rho_bar", "lambda_con",
               "l_con"};
  t.kinds.assign(t.columns.size(), store::ColumnKind::kNumber);
  for (const auto& i : its) {
    t.rows.push_back({NumberCell(i.iteration), NumberCell(i.samples_per_s, 4),
                      NumberCell(i.policy_loss), NumberCell(i.value_loss), NumberCell(i.entropy),
                      NumberCell(i.kl), NumberCell(i.lr), NumberCell(i.mean_episode_length, 4),
                      NumberCell(i.mean_return), NumberCell(i.success_rate, 4),
                      NumberCell(i.rho_bar), NumberCell(i.lambda_con), NumberCell(i.l_con)});
  }
  return t;
}

}  // namespace

int StatsMain(const std::vector<std::string>& args) {
  std::string db_path, format = "table", role;
  int64_t from = 0, limit = -1;
  std::vector<std::string> what;
  FlagParser flags(
      "rgmt stats bins|clips|actors|iterations --db RUN/run.db [--format table|csv|json]",
      "Read-only queries of a run's database, safe while the run is live:\n"
      "  bins        per-bin failure EMA and sampling probability (--role "
      "acquisition|consolidation)\n"
      "  clips       clips, their stratification set and completion rate\n"
      "  actors      actor liveness (distributed runs)\n"
      "  iterations  learner curves, one row per update (--from N, --limit N)");
  flags.SetPositionals("WHAT", &what, "bins, clips, actors or iterations", 1);
  flags.AddString("db", &db_path, "the run database (RUN/run.db)", true);
  flags.AddString("format", &format, "table, csv or json");
  flags.AddString("role", &role, "bins of one role only");
  flags.AddInt("from", &from, "iterations from this one");
  flags.AddInt("limit", &limit, "at most this many iterations (-1 = all)");
  if (auto rc = ParseOrExit(flags, args, "stats")) return *rc;
  StatusOr<store::OutputFormat> fmt = store::ParseOutputFormat(format);
  if (!fmt.ok()) {
    std::cerr << "rgmt stats: " << fmt.status().message() << "\n";
    return kExitBadInput;
  }
  StatusOr<std::unique_ptr<store::RunDb>> db = store::RunDb::Open(db_path, store::Mode::kReadOnly);
  if (!db.ok()) {
    std::cerr << "rgmt stats: " << db.status().message() << "\n";
    return kExitBadInput;
  }
  // A damaged file can answer a query with rows it never held (found by StatsCliTest).
  if (Status s = (*db)->CheckIntegrity(); !s.ok()) {
    std::cerr << "rgmt stats: " << s.message() << "\n";
    return kExitBadInput;
  }
  StatusOr<store::Table> table =
      InvalidArgumentError("unknown query '" + what[0] + "' (bins, clips, actors, iterations)");
  if (what[0] == "bins")
    table = BinsTable(db->get(), role);
  else if (what[0] == "clips")
    table = ClipsTable(db->get());
  else if (what[0] == "actors")
    table = ActorsTable(db->get());
  else if (what[0] == "iterations")
    table = IterationsTable(db->get(), from, limit);
  if (!table.ok()) {
    std::cerr << "rgmt stats: " << table.status().message() << "\n";
    return ExitCodeFor(table.status());  // 2 for a damaged database (kDataLoss), as for bad input
  }
  std::cout << store::FormatTable(*table, *fmt);
  return kExitOk;
}

}  // namespace rgmt::deploy
