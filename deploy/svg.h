// Minimal inline-SVG charts for `rgmt report` (self-contained HTML, no scripts or network
// needed to draw them). Every chart is an <svg class="rgmt-chart"> carrying data-title and
// data-points (the number of finite values drawn), so a test can check each one has data.
#ifndef RGMT_DEPLOY_SVG_H_
#define RGMT_DEPLOY_SVG_H_

#include <string>
#include <vector>

namespace rgmt::deploy::svg {

struct Series {
  std::string name;
  std::vector<double> x, y;  // NaN y values are gaps
};

// Lines over a shared x axis, auto-scaled, with a legend.
std::string LineChart(const std::string& title, const std::string& x_label, const std::string& y_label,
                      const std::vector<Series>& series);

struct BarGroup {
  std::string name;            // one group per category (e.g. a checkpoint)
  std::vector<double> values;  // one bar per series
};
// Grouped bars; `series_names` label the bars of each group (legend).
std::string BarChart(const std::string& title, const std::string& y_label, const std::vector<std::string>& series_names,
                     const std::vector<BarGroup>& groups);

// Rows x columns of values as colour (white -> dark red, scale from 0 to the max), with row
// labels and a colour bar. NaN cells are grey (e.g. after a fall).
std::string Heatmap(const std::string& title, const std::string& x_label, const std::string& value_label,
                    const std::vector<std::string>& row_labels, const std::vector<std::vector<double>>& rows);

// HTML-escapes text.
std::string Escape(const std::string& text);

}  // namespace rgmt::deploy::svg

#endif  // RGMT_DEPLOY_SVG_H_
