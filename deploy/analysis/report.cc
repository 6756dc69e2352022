#include "deploy/analysis/report.h"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <functional>
#include <map>
#include <vector>

#include "common/config/config.h"
#include "common/config/variant.h"
#include "common/eval/evaluate.h"
#include "common/metrics/metrics.h"
#include "common/metrics_log/csv_logger.h"
#include "common/motion/library.h"
#include "common/motion/motion_view.h"
#include "common/nn/network_io.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "deploy/analysis/render.h"
#include "deploy/analysis/svg.h"

namespace rgmt::deploy {
namespace {

const double kNan = std::nan("");

std::string F(double v, const char* fmt = "%.2f") {
  if (!std::isfinite(v)) return "-";
  char b[48];
  std::snprintf(b, sizeof(b), fmt, v);
  return b;
}

struct SetMetrics {
  int clips = 0;
  eval::SeedSpread spread;
};

// Whether RUN/config.textproto names a variant with STAR (Full, w/o L_con, fixed lambda).
bool UsesStar(const std::string& run) {
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(run + "/config.textproto", {});
  if (!cfg.ok()) return false;
  StatusOr<config::VariantSettings> v = config::SettingsForVariant(cfg->variant(), cfg->pace());
  return v.ok() && v->use_star;
}

StatusOr<SetMetrics> Evaluate(const nn::Policy& policy,
                              std::shared_ptr<const motion::MotionLibrary> library,
                              const std::vector<motion::ClipRef>& clips,
                              const eval::EvalOptions& eo) {
  SetMetrics out;
  out.clips = static_cast<int>(clips.size());
  if (clips.empty()) return out;
  RGMT_ASSIGN_OR_RETURN(std::vector<eval::RolloutResult> rs,
                        eval::EvaluateClips(policy, library, clips, eo));
  out.spread = eval::SummarizeOverSeeds(rs);
  return out;
}

std::string Base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t a = static_cast<unsigned char>(bytes[i]);
    const uint32_t b = i + 1 < bytes.size() ? static_cast<unsigned char>(bytes[i + 1]) : 0;
    const uint32_t c = i + 2 < bytes.size() ? static_cast<unsigned char>(bytes[i + 2]) : 0;
    const uint32_t v = (a << 16) | (b << 8) | c;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

// Videos of `policy` on the best and the worst of `clips` (one rollout each from the first
// frame, seed 1: longest survival, then lowest MPJPE), as <figure>s with WebM data: URIs.
StatusOr<std::string> ClipVideos(const config::RunConfig& cfg, const nn::Policy& policy,
                                 const std::string& label,
                                 std::shared_ptr<const motion::MotionLibrary> library,
                                 const std::vector<motion::ClipRef>& clips,
                                 const eval::EvalOptions& eo, const ReportOptions& o) {
  if (clips.empty()) return std::string();
  eval::EvalOptions vo = eo;
  vo.seeds = {1};
  RGMT_ASSIGN_OR_RETURN(std::vector<eval::RolloutResult> rs,
                        eval::EvaluateClips(policy, library, clips, vo));
  auto score = [&](const eval::RolloutResult& r) {
    return static_cast<double>(r.metrics.frames) / clips[r.clip].num_frames * 1e6 -
           r.metrics.mpjpe_mm;
  };
  size_t best = 0, worst = 0;
  for (size_t i = 1; i < rs.size(); ++i) {
    if (score(rs[i]) > score(rs[best])) best = i;
    if (score(rs[i]) < score(rs[worst])) worst = i;
  }
  std::vector<std::pair<std::string, size_t>> picks = {{"best", best}};
  if (worst != best) picks.push_back({"worst", worst});
  std::string html;
  for (const auto& [kind, i] : picks) {
    const motion::ClipRef& clip = clips[rs[i].clip];
    RenderOptions ro;
    ro.width = 320;
    ro.height = 240;
    ro.max_seconds = o.video_seconds;
    ro.frame_stride = 2;
    ro.shadows = false;
    const std::string path = o.out + "." + kind + ".webm";
    RGMT_ASSIGN_OR_RETURN(RenderReport r, RenderClip(cfg, &policy, library, clip, ro, path));
    StatusOr<std::string> bytes = ReadFile(path);
    std::error_code ec;
    std::filesystem::remove(path, ec);
    if (!bytes.ok()) return bytes.status();
    const metrics::RolloutMetrics& m = rs[i].metrics;
    html +=
        "<figure><video class=\"rgmt-video\" autoplay loop muted playsinline width=\"320\" "
        "height=\"240\" "
        "src=\"data:video/webm;base64," +
        Base64(*bytes) + "\"></video><figcaption>" + svg::Escape(kind) + ": " +
        svg::Escape(r.clip_name) + " &mdash; " +
        (m.success ? std::string("reached the end") : "fell at frame " + std::to_string(m.frames)) +
        " of " + std::to_string(clip.num_frames) + ", MPJPE " + F(m.mpjpe_mm) + " mm (" +
        svg::Escape(label) + ", first " + F(o.video_seconds) + " s)</figcaption></figure>";
  }
  return html;
}

std::string Cells(const SetMetrics& m) {
  if (m.clips == 0) return "<td>-</td><td>-</td><td>-</td><td>-</td>";
  auto pm = [](const metrics::MeanStd& x) { return F(x.mean) + " &plusmn; " + F(x.std); };
  const eval::SeedSpread& g = m.spread;
  return "<td>" + F(g.success.mean) + "</td><td>" + pm(g.mpjpe) + "</td><td>" + pm(g.dvel) +
         "</td><td>" + pm(g.dacc) + "</td>";
}

// One run's iterations, named by its folder.
struct Curve {
  std::string name;
  std::vector<store::IterationRow> rows;
};

// Each run's curve; the first run database with a stratification sets *sets_db when empty.
StatusOr<std::vector<Curve>> LoadCurves(const std::vector<std::string>& runs,
                                        std::string* sets_db) {
  std::vector<Curve> curves;
  for (const std::string& run : runs) {
    const std::string db_path = run + "/run.db";
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<store::RunDb> db,
                          store::RunDb::Open(db_path, store::Mode::kReadOnly));
    RGMT_RETURN_IF_ERROR(db->CheckIntegrity());
    RGMT_ASSIGN_OR_RETURN(std::vector<store::IterationRow> rows, db->ListIterations());
    curves.push_back({std::filesystem::path(run).filename().string(), std::move(rows)});
    if (!sets_db->empty()) continue;
    RGMT_ASSIGN_OR_RETURN(std::vector<store::ClipRow> clips, db->ListClips());
    for (const store::ClipRow& c : clips) {
      if (c.set != store::ClipSet::kUnassigned) {
        *sets_db = db_path;
        break;
      }
    }
  }
  return curves;
}

// "Learning curves": one chart per training statistic, every run a series; STAR's pool |P|
// from metrics.csv (the runs database has no column for it).
std::string LearningCurves(const std::vector<std::string>& runs, const std::vector<Curve>& curves) {
  struct Metric {
    const char* title;
    const char* unit;
    std::function<double(const store::IterationRow&)> get;
    bool log_y = false;
  };
  const std::vector<Metric> metrics_list = {
      {"Episode return", "return",
       [](const store::IterationRow& r) { return r.mean_return.value_or(kNan); }},
      {"Episode length", "steps",
       [](const store::IterationRow& r) { return r.mean_episode_length.value_or(kNan); }},
      {"KL divergence", "KL(old || new)", [](const store::IterationRow& r) { return r.kl; }},
      {"Learning rate", "lr", [](const store::IterationRow& r) { return r.lr; }, true},
      {"rho_bar (PACE progress)", "rho_bar",
       [](const store::IterationRow& r) { return r.rho_bar.value_or(kNan); }},
      {"lambda_con (consolidation weight)", "lambda_con",
       [](const store::IterationRow& r) { return r.lambda_con.value_or(kNan); }},
  };
  std::string html;
  for (const Metric& mt : metrics_list) {
    std::vector<svg::Series> series;
    for (const Curve& c : curves) {
      svg::Series s{c.name, {}, {}};
      for (const store::IterationRow& r : c.rows) {
        s.x.push_back(static_cast<double>(r.iteration));
        s.y.push_back(mt.get(r));
      }
      series.push_back(std::move(s));
    }
    html += svg::LineChart(mt.title, "update", mt.unit, series, {.log_y = mt.log_y});
  }
  std::vector<svg::Series> pool;
  for (size_t i = 0; i < curves.size(); ++i) {
    // Stage I runs log 0 (no STAR); an empty pool in a STAR run is worth seeing. Runs
    // without metrics.csv or the column are left out.
    if (!UsesStar(runs[i])) continue;
    StatusOr<metrics_log::MetricsColumn> col = metrics_log::ReadMetricsColumn(runs[i], "star/pool");
    if (col.ok() && !col->steps.empty())
      pool.push_back({curves[i].name, std::move(col->steps), std::move(col->values)});
  }
  if (!pool.empty()) html += svg::LineChart("STAR pool size |P|", "update", "transitions", pool);
  return html;
}

// "Acquisition and retention": each run's in-training generalist / specialist success; the
// runs without evaluations listed in *missing.
std::string RetentionCharts(const std::vector<Curve>& curves, std::string* missing) {
  std::string html;
  for (const Curve& c : curves) {
    svg::Series g{"generalist success", {}, {}}, sp{"specialist success", {}, {}};
    for (const store::IterationRow& r : c.rows) {
      if (!r.generalist_success && !r.specialist_success) continue;
      g.x.push_back(static_cast<double>(r.iteration));
      g.y.push_back(r.generalist_success.value_or(kNan));
      sp.x.push_back(static_cast<double>(r.iteration));
      sp.y.push_back(r.specialist_success.value_or(kNan));
    }
    if (g.x.empty()) {
      *missing += "<li>" + svg::Escape(c.name) +
                  ": no evaluations during training (eval.every_updates)</li>";
      continue;
    }
    html += svg::LineChart(c.name + ": generalist vs specialist success", "update", "success rate",
                           {g, sp});
  }
  return html;
}

// The clips the checkpoints are evaluated on: D_m / D_c of the stratification in sets_db,
// else the whole library as the generalist set.
struct EvalSets {
  std::shared_ptr<const motion::MotionLibrary> library;
  std::vector<motion::ClipRef> all, generalist, specialist;
  std::string note;
};

StatusOr<EvalSets> LoadEvalSets(const config::RunConfig& cfg, const std::string& sets_db) {
  EvalSets sets;
  RGMT_ASSIGN_OR_RETURN(motion::MotionLibrary lib_value,
                        motion::LoadConfiguredLibrary(cfg.motions()));
  sets.library = std::make_shared<const motion::MotionLibrary>(std::move(lib_value));
  sets.all = motion::AllClips(*sets.library);
  sets.note = "the whole library (no stratification found)";
  if (!sets_db.empty()) {
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<store::RunDb> db,
                          store::RunDb::Open(sets_db, store::Mode::kReadOnly));
    RGMT_ASSIGN_OR_RETURN(std::vector<store::ClipRow> rows, db->ListClips());
    for (const store::ClipRow& r : rows) {
      if (r.id < 0 || r.id >= static_cast<int64_t>(sets.all.size()) ||
          sets.all[r.id].num_frames < 2)
        continue;
      if (r.set == store::ClipSet::kMastered) sets.generalist.push_back(sets.all[r.id]);
      if (r.set == store::ClipSet::kChallenging) sets.specialist.push_back(sets.all[r.id]);
    }
    sets.note = "D_m / D_c of " + sets_db;
  }
  if (sets.generalist.empty() && sets.specialist.empty()) {
    for (const motion::ClipRef& c : sets.all) {
      if (c.num_frames >= 2) sets.generalist.push_back(c);
    }
  }
  return sets;
}

// The heatmap's clip: the first clip of `motion_name` when given, else the first
// specialist (or generalist) clip.
StatusOr<motion::ClipRef> HeatmapClip(const EvalSets& sets, const std::string& motion_name) {
  if (motion_name.empty())
    return !sets.specialist.empty() ? sets.specialist.front() : sets.generalist.front();
  for (const motion::ClipRef& c : sets.all) {
    if (sets.library->motions(c.motion).name() == motion_name && c.num_frames >= 2) return c;
  }
  return InvalidArgumentError("--heatmap-motion: no motion '" + motion_name + "' in the library");
}

// The evaluation of every checkpoint: the paper's table, the trade-off bars and the
// per-frame error heatmap.
struct CheckpointFigures {
  std::string table;
  std::string tradeoff_svg;
  std::string heat_svg;
};

StatusOr<CheckpointFigures> EvaluateCheckpoints(
    const std::vector<std::pair<std::string, std::string>>& ckpts, const EvalSets& sets,
    const eval::EvalOptions& eo, const motion::ClipRef& heat_clip) {
  CheckpointFigures out;
  out.table =
      "<table><thead><tr><th rowspan=\"2\">Method</th><th colspan=\"4\">Generalist (" +
      std::to_string(sets.generalist.size()) + " clips)</th><th colspan=\"4\">Specialist (" +
      std::to_string(sets.specialist.size()) +
      " clips)</th></tr><tr><th>Succ. (%) &uarr;</th><th>E<sub>MPJPE</sub> "
      "&darr;</th><th>d<sub>vel</sub> "
      "&darr;</th><th>d<sub>acc</sub> &darr;</th><th>Succ. (%) &uarr;</th><th>E<sub>MPJPE</sub> "
      "&darr;</th><th>d<sub>vel</sub> &darr;</th><th>d<sub>acc</sub> "
      "&darr;</th></tr></thead><tbody>";
  std::vector<svg::BarGroup> tradeoff;
  std::vector<std::string> heat_labels;
  std::vector<std::vector<double>> heat_rows;
  for (const auto& [label, path] : ckpts) {
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<nn::Policy> policy, nn::LoadPolicy(path));
    RGMT_ASSIGN_OR_RETURN(SetMetrics g, Evaluate(*policy, sets.library, sets.generalist, eo));
    RGMT_ASSIGN_OR_RETURN(SetMetrics s, Evaluate(*policy, sets.library, sets.specialist, eo));
    out.table += "<tr><td>" + svg::Escape(label) + "</td>" + Cells(g) + Cells(s) + "</tr>";
    const double gs = g.clips ? g.spread.success.mean : kNan,
                 ss = s.clips ? s.spread.success.mean : kNan;
    const double avg =
        std::isfinite(gs) && std::isfinite(ss) ? 0.5 * (gs + ss) : (std::isfinite(gs) ? gs : ss);
    tradeoff.push_back({label, {gs, ss, avg}});
    eval::EvalOptions ho = eo;
    ho.seeds = {1};
    ho.per_frame_errors = true;
    RGMT_ASSIGN_OR_RETURN(std::vector<eval::RolloutResult> hr,
                          eval::EvaluateClips(*policy, sets.library, {heat_clip}, ho));
    std::vector<double> row(static_cast<size_t>(heat_clip.num_frames), kNan);
    for (size_t f = 0; f < hr[0].frame_mpjpe_mm.size() && f < row.size(); ++f)
      row[f] = hr[0].frame_mpjpe_mm[f];
    heat_labels.push_back(label);
    heat_rows.push_back(std::move(row));
  }
  out.table += "</tbody></table>";
  out.tradeoff_svg = svg::BarChart("Generalist / specialist trade-off", "success rate (%)",
                                   {"generalist", "specialist", "equally weighted"}, tradeoff);
  const std::string heat_name =
      sets.library->motions(heat_clip.motion).name() + " clip " + std::to_string(heat_clip.clip);
  out.heat_svg = svg::Heatmap("Per-frame tracking error: " + heat_name, "frame", "mm MPJPE",
                              heat_labels, heat_rows);
  return out;
}

// The page's sections, in order.
struct ReportSections {
  std::string runs_list, curves, retention, retention_missing, sets_note, table, tradeoff, heat,
      videos;
  int seeds = 0;
  double height_threshold_m = 0;
};

// The self-contained page; its scripts write "charts=N empty=M rows=R" into #rgmt-check and
// "videos=N loaded=K" into #rgmt-videos (the browser test reads them).
std::string ReportPage(const ReportSections& s) {
  char when[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(when, sizeof(when), "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  return "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>rgmt report</title><style>"
         "body{font-family:sans-serif;margin:24px;max-width:1400px}h1{font-size:22px}h2{font-size:"
         "18px;margin-top:28px}"
         "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #bbb;padding:4px "
         "8px;text-align:center}"
         "th{background:#eef3fb}.charts{display:flex;flex-wrap:wrap;gap:8px}#rgmt-check{color:#888;"
         "font-size:11px}"
         "</style></head><body><h1>rgmt report</h1><p>Generated " +
         std::string(when) + ". Runs:</p><ul>" + s.runs_list +
         "</ul><h2>Learning curves</h2><div class=\"charts\">" + s.curves +
         "</div><h2>Acquisition and retention during training</h2><div class=\"charts\">" +
         s.retention + "</div>" +
         (s.retention_missing.empty() ? "" : "<ul>" + s.retention_missing + "</ul>") +
         "<h2>Generalist and specialist motion tracking</h2><p>Sets: " + svg::Escape(s.sets_note) +
         "; " + std::to_string(s.seeds) +
         " seed(s), mean &plusmn; std over seeds; E<sub>MPJPE</sub> in mm, d<sub>vel</sub> in "
         "mm/frame, d<sub>acc</sub> "
         "in mm/frame<sup>2</sup>; each rollout from the clip's first frame to its end or to a "
         "root-height deviation "
         "over " +
         F(s.height_threshold_m) + " m.</p>" + s.table +
         "<h2>Generalist / specialist trade-off</h2>" + s.tradeoff +
         "<h2>Temporal tracking error</h2>" + s.heat +
         (s.videos.empty()
              ? std::string()
              : "<h2>Rollouts: the best and the worst clip</h2><div class=\"charts\">" + s.videos +
                    "</div><p>Robot solid, reference as the green ghost.</p>") +
         "<pre id=\"rgmt-check\">not checked</pre><pre "
         "id=\"rgmt-videos\"></pre><script>(function(){"
         "var "
         "v=document.querySelectorAll('video.rgmt-video'),n=0,out=document.getElementById('rgmt-"
         "videos');"
         "function show(){out.textContent='videos='+v.length+' loaded='+n;}"
         "v.forEach(function(e){function "
         "ok(){if(e.videoWidth>0&&!e.rgmtOk){e.rgmtOk=1;++n;show();}}"
         "if(e.readyState>=2)ok();e.addEventListener('loadeddata',ok);});show();})();(function(){"
         "var c=document.querySelectorAll('svg.rgmt-chart');"
         "var "
         "empty=[];c.forEach(function(s){if(!(+s.getAttribute('data-points')>0)||s."
         "querySelectorAll('path,rect,circle')"
         ".length<2)empty.push(s.getAttribute('data-title'));});document.getElementById('rgmt-"
         "check').textContent='charts='+"
         "c.length+' empty='+empty.length+(empty.length?' ('+empty.join('; ')+')':'')+' rows='+"
         "document.querySelectorAll('tbody tr').length;})();</script></body></html>\n";
}

}  // namespace

Status WriteReport(const ReportOptions& o) {
  if (o.runs.empty() && o.checkpoints.empty())
    return InvalidArgumentError("give at least one run folder");
  if (o.out.empty()) return InvalidArgumentError("-o (the HTML file) is required");
  const config::RunConfig& cfg = o.config;
  ReportSections page;
  std::string sets_db = o.sets_db;
  RGMT_ASSIGN_OR_RETURN(std::vector<Curve> curves, LoadCurves(o.runs, &sets_db));
  for (const Curve& c : curves) {
    page.runs_list +=
        "<li>" + svg::Escape(c.name) + ": " + std::to_string(c.rows.size()) + " updates</li>";
  }
  page.curves = LearningCurves(o.runs, curves);
  page.retention = RetentionCharts(curves, &page.retention_missing);

  RGMT_ASSIGN_OR_RETURN(EvalSets sets, LoadEvalSets(cfg, sets_db));
  page.sets_note = sets.note;
  std::vector<std::pair<std::string, std::string>> ckpts = o.checkpoints;
  if (ckpts.empty()) {
    for (const std::string& run : o.runs) {
      ckpts.push_back(
          {std::filesystem::path(run).filename().string(), run + "/checkpoints/latest.rgmtw"});
    }
  }
  eval::EvalOptions eo = eval::EvalOptions::FromConfig(cfg, o.seeds);
  eo.threads = o.threads;
  page.seeds = static_cast<int>(eo.seeds.size());
  page.height_threshold_m = cfg.eval().failure_height_threshold_m();
  RGMT_ASSIGN_OR_RETURN(motion::ClipRef heat_clip, HeatmapClip(sets, o.heatmap_motion));
  RGMT_ASSIGN_OR_RETURN(CheckpointFigures figures, EvaluateCheckpoints(ckpts, sets, eo, heat_clip));
  page.table = std::move(figures.table);
  page.tradeoff = std::move(figures.tradeoff_svg);
  page.heat = std::move(figures.heat_svg);
  if (o.videos && !ckpts.empty()) {
    std::vector<motion::ClipRef> both = sets.generalist;
    both.insert(both.end(), sets.specialist.begin(), sets.specialist.end());
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<nn::Policy> last, nn::LoadPolicy(ckpts.back().second));
    RGMT_ASSIGN_OR_RETURN(page.videos,
                          ClipVideos(cfg, *last, ckpts.back().first, sets.library, both, eo, o));
  }
  return WriteFileAtomic(o.out, ReportPage(page));
}

}  // namespace rgmt::deploy
