// Minimal inline-SVG charts for `rgmt report` (self-contained HTML, no scripts or network
// needed to draw them). Every chart is an <svg class="rgmt-chart"> carrying data-title and
// data-points (the number of finite values drawn), so a test can check each one has data.
#ifndef RGMT_DEPLOY_ANALYSIS_SVG_H_
#define RGMT_DEPLOY_ANALYSIS_SVG_H_

#include <string>
#include <vector>

namespace rgmt::deploy::svg {

struct Series {
  std::string name;
  std::vector<double> x, y;  // NaN y values are gaps
};

// Axis ticks as plotting libraries choose them (Vega's "nice" domain, matplotlib's
// MaxNLocator steps): values k * step with step = 1, 2 or 5 x 10^k, the domain [lo, hi]
// widened to the ticks around the data. A log axis ticks at decades, and at 2 and 5 x 10^k
// when the data span less than three decades.
struct Ticks {
  double lo = 0, hi = 1;
  std::vector<double> values;
  double step = 0.2;  // linear axes
  bool log = false;
};
// At most max_intervals + 1 ticks.
Ticks NiceTicks(double lo, double hi, int max_intervals = 6);
// lo, hi > 0.
Ticks LogTicks(double lo, double hi);
// "0.25", "1500", "2e-5": as many digits as `step` resolves; m e k form below 1e-3, from
// 1e5 on, or always with `scientific`.
std::string TickLabel(double value, double step, bool scientific = false);

struct LineOptions {
  bool log_y = false;  // non-positive values are then gaps
};
// Lines over a shared x axis, auto-scaled, with a legend. A series with a single point is
// drawn as a marker labelled with its value.
std::string LineChart(const std::string& title, const std::string& x_label,
                      const std::string& y_label, const std::vector<Series>& series,
                      const LineOptions& options = {});

struct BarGroup {
  std::string name;            // one group per category (e.g. a checkpoint)
  std::vector<double> values;  // one bar per series
};
// Grouped bars; `series_names` label the bars of each group (legend).
std::string BarChart(const std::string& title, const std::string& y_label,
                     const std::vector<std::string>& series_names,
                     const std::vector<BarGroup>& groups);

// Rows x columns of values as colour (white -> dark red, scale from 0 to the max), with row
// labels and a colour bar. NaN cells are grey (e.g. after a fall).
std::string Heatmap(const std::string& title, const std::string& x_label,
                    const std::string& value_label, const std::vector<std::string>& row_labels,
                    const std::vector<std::vector<double>>& rows);

// HTML-escapes text.
std::string Escape(const std::string& text);

}  // namespace rgmt::deploy::svg

#endif  // RGMT_DEPLOY_ANALYSIS_SVG_H_
