#include "deploy/svg.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace rgmt::deploy::svg {
namespace {

constexpr const char* kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
constexpr int kW = 640, kH = 300, kLeft = 60, kRight = 150, kTop = 30, kBottom = 40;

std::string F(double v, const char* fmt = "%.1f") {
  char b[48];
  std::snprintf(b, sizeof(b), fmt, v);
  return b;
}

// A "nice" tick label.
std::string Tick(double v) {
  const double a = std::abs(v);
  if (a != 0 && (a < 1e-2 || a >= 1e5)) return F(v, "%.1e");
  if (a < 1) return F(v, "%.3g");
  return F(v, "%.4g");
}

std::string Open(const std::string& title, int points, int width = kW, int height = kH) {
  return "<svg class=\"rgmt-chart\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(width) +
         "\" height=\"" + std::to_string(height) + "\" viewBox=\"0 0 " + std::to_string(width) + " " +
         std::to_string(height) + "\" data-title=\"" + Escape(title) + "\" data-points=\"" + std::to_string(points) +
         "\"><title>" + Escape(title) + "</title><text x=\"" + std::to_string(width / 2) +
         "\" y=\"18\" text-anchor=\"middle\" font-size=\"14\" font-weight=\"bold\">" + Escape(title) + "</text>";
}

std::string Axes(double x0, double x1, double y0, double y1, const std::string& xl, const std::string& yl,
                 bool x_ticks = true) {
  const int pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  std::string s = "<rect x=\"" + std::to_string(kLeft) + "\" y=\"" + std::to_string(kTop) + "\" width=\"" +
                  std::to_string(pw) + "\" height=\"" + std::to_string(ph) + "\" fill=\"none\" stroke=\"#999\"/>";
  for (int i = 0; i <= 4; ++i) {
    const double fy = kTop + ph - ph * i / 4.0, fx = kLeft + pw * i / 4.0;
    s += "<line x1=\"" + F(kLeft) + "\" x2=\"" + F(kLeft + pw) + "\" y1=\"" + F(fy) + "\" y2=\"" + F(fy) +
         "\" stroke=\"#eee\"/>";
    s += "<text x=\"" + F(kLeft - 4) + "\" y=\"" + F(fy + 4) + "\" text-anchor=\"end\" font-size=\"10\">" +
         Tick(y0 + (y1 - y0) * i / 4.0) + "</text>";
    if (x_ticks) {
      s += "<text x=\"" + F(fx) + "\" y=\"" + F(kTop + ph + 14) + "\" text-anchor=\"middle\" font-size=\"10\">" +
           Tick(x0 + (x1 - x0) * i / 4.0) + "</text>";
    }
  }
  s += "<text x=\"" + F(kLeft + pw / 2.0) + "\" y=\"" + F(kH - 6) + "\" text-anchor=\"middle\" font-size=\"11\">" +
       Escape(xl) + "</text>";
  s += "<text x=\"14\" y=\"" + F(kTop + ph / 2.0) + "\" text-anchor=\"middle\" font-size=\"11\" transform=\"rotate(-90 14 " +
       F(kTop + ph / 2.0) + ")\">" + Escape(yl) + "</text>";
  return s;
}

std::string Legend(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) {
    const double y = kTop + 10 + 16.0 * i;
    s += "<rect x=\"" + F(kW - kRight + 10) + "\" y=\"" + F(y - 8) + "\" width=\"10\" height=\"10\" fill=\"" +
         kPalette[i % 10] + "\"/><text x=\"" + F(kW - kRight + 24) + "\" y=\"" + F(y + 1) + "\" font-size=\"11\">" +
         Escape(names[i]) + "</text>";
  }
  return s;
}

void Range(double* lo, double* hi) {
  if (!std::isfinite(*lo)) {
    *lo = 0;
    *hi = 1;
  }
  if (*hi - *lo < 1e-12) {
    *lo -= 0.5;
    *hi += 0.5;
  }
}

}  // namespace

std::string Escape(const std::string& t) {
  std::string o;
  for (char c : t) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string LineChart(const std::string& title, const std::string& xl, const std::string& yl,
                      const std::vector<Series>& series) {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  int points = 0;
  for (const Series& s : series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.y[i]) || !std::isfinite(s.x[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
      ++points;
    }
  }
  Range(&x0, &x1);
  Range(&y0, &y1);
  const int pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  auto px = [&](double x) { return kLeft + pw * (x - x0) / (x1 - x0); };
  auto py = [&](double y) { return kTop + ph - ph * (y - y0) / (y1 - y0); };
  std::string s = Open(title, points) + Axes(x0, x1, y0, y1, xl, yl);
  std::vector<std::string> names;
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& se = series[k];
    names.push_back(se.name);
    std::string d;
    bool pen = false;
    int n = 0;
    for (size_t i = 0; i < se.x.size() && i < se.y.size(); ++i) {
      if (!std::isfinite(se.y[i])) {
        pen = false;
        continue;
      }
      d += pen ? 'L' : 'M';
      d += F(px(se.x[i]), "%.2f");
      d += ',';
      d += F(py(se.y[i]), "%.2f");
      pen = true;
      ++n;
    }
    if (n == 1) {  // a single point: a dot
      for (size_t i = 0; i < se.x.size(); ++i) {
        if (std::isfinite(se.y[i])) {
          s += "<circle cx=\"" + F(px(se.x[i])) + "\" cy=\"" + F(py(se.y[i])) + "\" r=\"3\" fill=\"" + kPalette[k % 10] + "\"/>";
        }
      }
    }
    if (!d.empty()) {
      s += "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + kPalette[k % 10] + "\" stroke-width=\"1.5\"/>";
    }
  }
  return s + Legend(names) + "</svg>";
}

std::string BarChart(const std::string& title, const std::string& yl, const std::vector<std::string>& series_names,
                     const std::vector<BarGroup>& groups) {
  double y1 = 0;
  int points = 0;
  for (const BarGroup& g : groups) {
    for (double v : g.values) {
      if (!std::isfinite(v)) continue;
      y1 = std::max(y1, v);
      ++points;
    }
  }
  if (y1 <= 0) y1 = 1;
  const int pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  std::string s = Open(title, points) + Axes(0, static_cast<double>(groups.size()), 0, y1, "", yl, false);
  const double gw = pw / std::max<double>(1, groups.size());
  const double bw = gw * 0.8 / std::max<size_t>(1, series_names.size());
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const BarGroup& g = groups[gi];
    for (size_t k = 0; k < g.values.size(); ++k) {
      const double v = g.values[k];
      if (!std::isfinite(v)) continue;
      const double h = ph * v / y1, x = kLeft + gw * gi + gw * 0.1 + bw * k;
      s += "<rect x=\"" + F(x, "%.2f") + "\" y=\"" + F(kTop + ph - h, "%.2f") + "\" width=\"" + F(bw * 0.95, "%.2f") +
           "\" height=\"" + F(std::max(h, 0.5), "%.2f") + "\" fill=\"" + kPalette[k % 10] + "\"><title>" +
           Escape(g.name + " / " + (k < series_names.size() ? series_names[k] : "") + ": " + F(v, "%.3g")) +
           "</title></rect>";
    }
    s += "<text x=\"" + F(kLeft + gw * (gi + 0.5)) + "\" y=\"" + F(kTop + ph + 26) +
         "\" text-anchor=\"middle\" font-size=\"10\">" + Escape(g.name) + "</text>";
  }
  return s + Legend(series_names) + "</svg>";
}

std::string Heatmap(const std::string& title, const std::string& xl, const std::string& value_label,
                    const std::vector<std::string>& labels, const std::vector<std::vector<double>>& rows) {
  double vmax = 0;
  int points = 0;
  size_t cols = 0;
  for (const auto& r : rows) {
    cols = std::max(cols, r.size());
    for (double v : r) {
      if (!std::isfinite(v)) continue;
      vmax = std::max(vmax, v);
      ++points;
    }
  }
  if (vmax <= 0) vmax = 1;
  const int row_h = 28, height = kTop + row_h * static_cast<int>(std::max<size_t>(1, rows.size())) + 60;
  const int left = 150, pw = kW + 100 - left - 80;
  std::string s = Open(title, points, kW + 100, height);
  const double cw = pw / std::max<double>(1, cols);
  for (size_t r = 0; r < rows.size(); ++r) {
    const double y = kTop + row_h * r;
    s += "<text x=\"" + F(left - 6) + "\" y=\"" + F(y + row_h / 2.0 + 4) + "\" text-anchor=\"end\" font-size=\"11\">" +
         Escape(r < labels.size() ? labels[r] : "") + "</text>";
    for (size_t c = 0; c < rows[r].size(); ++c) {
      const double v = rows[r][c];
      std::string fill = "#ccc";
      if (std::isfinite(v)) {
        const double u = std::clamp(v / vmax, 0.0, 1.0);
        const int g = static_cast<int>(255 * (1 - u)), rr = static_cast<int>(255 - 100 * u);
        fill = "rgb(" + std::to_string(rr) + "," + std::to_string(g) + "," + std::to_string(g) + ")";
      }
      s += "<rect x=\"" + F(left + cw * c, "%.2f") + "\" y=\"" + F(y) + "\" width=\"" + F(cw + 0.3, "%.2f") +
           "\" height=\"" + std::to_string(row_h - 2) + "\" fill=\"" + fill + "\"/>";
    }
  }
  const double yb = kTop + row_h * rows.size() + 10;
  s += "<text x=\"" + F(left + pw / 2.0) + "\" y=\"" + F(yb + 30) + "\" text-anchor=\"middle\" font-size=\"11\">" +
       Escape(xl) + " (" + std::to_string(cols) + ")</text>";
  for (int i = 0; i <= 10; ++i) {
    const double u = i / 10.0;
    const int g = static_cast<int>(255 * (1 - u)), rr = static_cast<int>(255 - 100 * u);
    s += "<rect x=\"" + F(left + pw * 0.6 + 12.0 * i) + "\" y=\"" + F(yb) + "\" width=\"12\" height=\"10\" fill=\"rgb(" +
         std::to_string(rr) + "," + std::to_string(g) + "," + std::to_string(g) + ")\"/>";
  }
  s += "<text x=\"" + F(left + pw * 0.6 + 140) + "\" y=\"" + F(yb + 9) + "\" font-size=\"10\">0 .. " + F(vmax) + " " +
       Escape(value_label) + "</text>";
  return s + "</svg>";
}

}  // namespace rgmt::deploy::svg
