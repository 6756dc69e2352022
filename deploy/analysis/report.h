// `rgmt report RUN... -o report.html`: one self-contained HTML page (inline SVG, no network)
// of one or more runs (Sec. "Experiments"):
//  - learning curves per run: return, episode length, KL, learning rate, rho_bar, lambda_con;
//  - generalist vs specialist success over training (the evaluations during training);
//  - the metric table in the layout of the paper's results table: per checkpoint, success,
//    MPJPE, d_vel, d_acc (mean +- std over seeds) on the generalist set (D_m; the whole
//    library before a stratification) and the specialist set (D_c);
//  - the generalist / specialist trade-off chart (both success rates and their mean);
//  - a per-frame tracking-error heatmap of every checkpoint over one clip;
//  - videos of the last checkpoint on its best and its worst clip (deploy/analysis/render.h: WebM
//    embedded as data: URIs, so the page stays self-contained).
// A small inline script checks, once the page is loaded, that every chart has data and
// writes the result into #rgmt-check, and counts the videos that load into #rgmt-videos (the
// report test reads both from headless Chromium).
#ifndef RGMT_DEPLOY_ANALYSIS_REPORT_H_
#define RGMT_DEPLOY_ANALYSIS_REPORT_H_

#include <string>
#include <utility>
#include <vector>

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::deploy {

struct ReportOptions {
  std::vector<std::string> runs;  // run folders: curves from RUN/run.db
  // (label, checkpoint) to evaluate; empty = RUN/checkpoints/latest.rgmtw of each run, labelled
  // with the run folder's name.
  std::vector<std::pair<std::string, std::string>> checkpoints;
  std::string out;             // the HTML file (written atomically)
  config::RunConfig config;    // motions, env and eval settings of the evaluation
  std::string sets_db;         // run.db with the stratification; "" = the first run's with one
  int seeds = 0;               // 0 = eval.num_seeds
  std::string heatmap_motion;  // motion name; "" = the first clip of the specialist set
  int threads = 0;             // evaluation threads, 0 = all cores
  bool videos = true;          // the best / worst clip videos
  double video_seconds = 4;    // of each clip, from its first frame
};

// Errors: unreadable runs or checkpoints (naming them), evaluation, the output file.
Status WriteReport(const ReportOptions& options);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_ANALYSIS_REPORT_H_
