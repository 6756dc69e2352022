#include "deploy/analysis/svg.h"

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

std::string Open(const std::string& title, int points, int width = kW, int height = kH) {
  return "<svg class=\"rgmt-chart\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
         std::to_string(width) + "\" height=\"" + std::to_string(height) + "\" viewBox=\"0 0 " +
         std::to_string(width) + " " + std::to_string(height) + "\" data-title=\"" + Escape(title) +
         "\" data-points=\"" + std::to_string(points) + "\"><title>" + Escape(title) +
         "</title><text x=\"" + std::to_string(width / 2) +
         "\" y=\"18\" text-anchor=\"middle\" font-size=\"14\" font-weight=\"bold\">" +
         Escape(title) + "</text>";
}

// Where a value sits along an axis, 0 at lo and 1 at hi.
double Frac(const Ticks& t, double v) {
  if (t.log) return (std::log10(v) - std::log10(t.lo)) / (std::log10(t.hi) - std::log10(t.lo));
  return (v - t.lo) / (t.hi - t.lo);
}

// A log axis that reaches below 1e-3 labels every tick in m e k form (5e-4, 1e-3).
std::string Label(const Ticks& t, double v) {
  return t.log ? TickLabel(v, v, t.lo < 1e-3 && v < 1e5) : TickLabel(v, t.step);
}

// Frame, grid lines and labels at the ticks; `x` null draws no x ticks.
std::string Axes(const Ticks* x, const Ticks& y, const std::string& xl, const std::string& yl) {
  const int pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  std::string s = "<rect x=\"" + std::to_string(kLeft) + "\" y=\"" + std::to_string(kTop) +
                  "\" width=\"" + std::to_string(pw) + "\" height=\"" + std::to_string(ph) +
                  "\" fill=\"none\" stroke=\"#999\"/>";
  for (double v : y.values) {
    const double fy = kTop + ph - ph * Frac(y, v);
    s += "<line x1=\"" + F(kLeft) + "\" x2=\"" + F(kLeft + pw) + "\" y1=\"" + F(fy) + "\" y2=\"" +
         F(fy) + "\" stroke=\"#eee\"/>";
    s += "<text class=\"y-tick\" x=\"" + F(kLeft - 4) + "\" y=\"" + F(fy + 4) +
         "\" text-anchor=\"end\" font-size=\"10\">" + Label(y, v) + "</text>";
  }
  if (x != nullptr) {
    for (double v : x->values) {
      const double fx = kLeft + pw * Frac(*x, v);
      s += "<text class=\"x-tick\" x=\"" + F(fx) + "\" y=\"" + F(kTop + ph + 14) +
           "\" text-anchor=\"middle\" font-size=\"10\">" + Label(*x, v) + "</text>";
    }
  }
  s += "<text x=\"" + F(kLeft + pw / 2.0) + "\" y=\"" + F(kH - 6) +
       "\" text-anchor=\"middle\" font-size=\"11\">" + Escape(xl) + "</text>";
  s += "<text x=\"14\" y=\"" + F(kTop + ph / 2.0) +
       "\" text-anchor=\"middle\" font-size=\"11\" transform=\"rotate(-90 14 " +
       F(kTop + ph / 2.0) + ")\">" + Escape(yl) + (y.log ? " (log)" : "") + "</text>";
  return s;
}

std::string Legend(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) {
    const double y = kTop + 10 + 16.0 * i;
    s += "<rect x=\"" + F(kW - kRight + 10) + "\" y=\"" + F(y - 8) +
         "\" width=\"10\" height=\"10\" fill=\"" + kPalette[i % 10] + "\"/><text x=\"" +
         F(kW - kRight + 24) + "\" y=\"" + F(y + 1) + "\" font-size=\"11\">" + Escape(names[i]) +
         "</text>";
  }
  return s;
}

}  // namespace

std::string Escape(const std::string& t) {
  std::string o;
  for (char c : t) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

Ticks NiceTicks(double lo, double hi, int max_ticks) {  // max_ticks: intervals
  if (!std::isfinite(lo) || !std::isfinite(hi)) lo = 0, hi = 1;
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo <= 1e-12 * std::max(std::abs(lo), std::abs(hi))) {  // a constant: a band around it
    const double pad = lo != 0 ? 0.1 * std::abs(lo) : 0.5;
    lo -= pad;
    hi += pad;
  }
  // The smallest step of 1, 2, 5 x 10^k whose widened domain has at most max_ticks intervals.
  const int intervals = std::max(1, max_ticks);
  const double mag = std::pow(10.0, std::floor(std::log10((hi - lo) / intervals)));
  double step = 10 * mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    const double c = m * mag;
    if (std::ceil(hi / c - 1e-9) - std::floor(lo / c + 1e-9) <= intervals) {
      step = c;
      break;
    }
  }
  Ticks t;
  t.step = step;
  const double k0 = std::floor(lo / step + 1e-9), k1 = std::ceil(hi / step - 1e-9);
  t.lo = k0 * step;
  t.hi = k1 * step;
  for (double k = k0; k <= k1 + 0.5; k += 1) t.values.push_back(k * step);
  return t;
}

Ticks LogTicks(double lo, double hi) {
  Ticks t;
  t.log = true;
  if (!(lo > 0) || !(hi > 0) || !std::isfinite(lo) || !std::isfinite(hi)) lo = 1, hi = 10;
  if (hi < lo) std::swap(lo, hi);
  double a = std::floor(std::log10(lo) + 1e-9), b = std::ceil(std::log10(hi) - 1e-9);
  if (b <= a) b = a + 1;
  t.lo = std::pow(10.0, a);
  t.hi = std::pow(10.0, b);
  const bool minor = b - a < 3;
  for (double e = a; e <= b + 0.5; e += 1) {
    const double d = std::pow(10.0, e);
    t.values.push_back(d);
    if (minor && e < b) {
      t.values.push_back(2 * d);
      t.values.push_back(5 * d);
    }
  }
  return t;
}

std::string TickLabel(double v, double step, bool scientific) {
  if (std::abs(v) < 1e-12 * std::max(1.0, std::abs(step))) return "0";
  const double a = std::abs(v);
  char b[48];
  if (scientific || a < 1e-3 || a >= 1e5) {
    // m e k with as many mantissa digits as the step resolves: 2e-5, 1.5e-5.
    const int e = static_cast<int>(std::floor(std::log10(a) + 1e-9));
    const int digits =
        std::max(1, e - static_cast<int>(std::floor(std::log10(std::abs(step)) + 1e-9)) + 1);
    std::snprintf(b, sizeof(b), "%.*ge%d", digits, v / std::pow(10.0, e), e);
    return b;
  }
  const int decimals =
      std::max(0, -static_cast<int>(std::floor(std::log10(std::abs(step)) + 1e-9)));
  std::snprintf(b, sizeof(b), "%.*f", decimals, v);
  return b;
}

std::string LineChart(const std::string& title, const std::string& xl, const std::string& yl,
                      const std::vector<Series>& series, const LineOptions& options) {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  int points = 0;
  auto drawn = [&](double y) { return std::isfinite(y) && (!options.log_y || y > 0); };
  for (const Series& s : series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!drawn(s.y[i]) || !std::isfinite(s.x[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
      ++points;
    }
  }
  const Ticks xt = points > 0 ? NiceTicks(x0, x1) : NiceTicks(0, 1);
  const Ticks yt = options.log_y ? (points > 0 ? LogTicks(y0, y1) : LogTicks(1, 10))
                                 : (points > 0 ? NiceTicks(y0, y1) : NiceTicks(0, 1));
  const int pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  auto px = [&](double x) { return kLeft + pw * Frac(xt, x); };
  auto py = [&](double y) { return kTop + ph - ph * Frac(yt, y); };
  std::string s = Open(title, points) + Axes(&xt, yt, xl, yl);
  std::vector<std::string> names;
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& se = series[k];
    names.push_back(se.name);
    std::string d;
    bool pen = false;
    int n = 0;
    for (size_t i = 0; i < se.x.size() && i < se.y.size(); ++i) {
      if (!drawn(se.y[i]) || !std::isfinite(se.x[i])) {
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
    if (n == 1) {  // a single point: a marker with its value
      for (size_t i = 0; i < se.x.size() && i < se.y.size(); ++i) {
        if (drawn(se.y[i]) && std::isfinite(se.x[i])) {
          s += "<circle class=\"marker\" cx=\"" + F(px(se.x[i])) + "\" cy=\"" + F(py(se.y[i])) +
               "\" r=\"4\" fill=\"" + kPalette[k % 10] + "\"/><text class=\"marker-value\" x=\"" +
               F(px(se.x[i]) + 6) + "\" y=\"" + F(py(se.y[i]) - 6) + "\" font-size=\"10\" fill=\"" +
               kPalette[k % 10] + "\">" + F(se.y[i], "%.4g") + "</text>";
        }
      }
      d.clear();
    }
    if (!d.empty()) {
      s += "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + kPalette[k % 10] +
           "\" stroke-width=\"1.5\"/>";
    }
  }
  return s + Legend(names) + "</svg>";
}

std::string BarChart(const std::string& title, const std::string& yl,
                     const std::vector<std::string>& series_names,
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
  const Ticks yt = NiceTicks(0, y1);
  y1 = yt.hi;
  const int pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  std::string s = Open(title, points) + Axes(nullptr, yt, "", yl);
  const double gw = pw / std::max<double>(1, groups.size());
  const double bw = gw * 0.8 / std::max<size_t>(1, series_names.size());
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const BarGroup& g = groups[gi];
    for (size_t k = 0; k < g.values.size(); ++k) {
      const double v = g.values[k];
      if (!std::isfinite(v)) continue;
      const double h = ph * v / y1, x = kLeft + gw * gi + gw * 0.1 + bw * k;
      s += "<rect x=\"" + F(x, "%.2f") + "\" y=\"" + F(kTop + ph - h, "%.2f") + "\" width=\"" +
           F(bw * 0.95, "%.2f") + "\" height=\"" + F(std::max(h, 0.5), "%.2f") + "\" fill=\"" +
           kPalette[k % 10] + "\"><title>" +
           Escape(g.name + " / " + (k < series_names.size() ? series_names[k] : "") + ": " +
                  F(v, "%.3g")) +
           "</title></rect>";
    }
    s += "<text x=\"" + F(kLeft + gw * (gi + 0.5)) + "\" y=\"" + F(kTop + ph + 26) +
         "\" text-anchor=\"middle\" font-size=\"10\">" + Escape(g.name) + "</text>";
  }
  return s + Legend(series_names) + "</svg>";
}

std::string Heatmap(const std::string& title, const std::string& xl, const std::string& value_label,
                    const std::vector<std::string>& labels,
                    const std::vector<std::vector<double>>& rows) {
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
  const int row_h = 28,
            height = kTop + row_h * static_cast<int>(std::max<size_t>(1, rows.size())) + 60;
  const int left = 150, pw = kW + 100 - left - 80;
  std::string s = Open(title, points, kW + 100, height);
  const double cw = pw / std::max<double>(1, cols);
  for (size_t r = 0; r < rows.size(); ++r) {
    const double y = kTop + row_h * r;
    s += "<text x=\"" + F(left - 6) + "\" y=\"" + F(y + row_h / 2.0 + 4) +
         "\" text-anchor=\"end\" font-size=\"11\">" + Escape(r < labels.size() ? labels[r] : "") +
         "</text>";
    for (size_t c = 0; c < rows[r].size(); ++c) {
      const double v = rows[r][c];
      std::string fill = "#ccc";
      if (std::isfinite(v)) {
        const double u = std::clamp(v / vmax, 0.0, 1.0);
        const int g = static_cast<int>(255 * (1 - u)), rr = static_cast<int>(255 - 100 * u);
        fill =
            "rgb(" + std::to_string(rr) + "," + std::to_string(g) + "," + std::to_string(g) + ")";
      }
      s += "<rect x=\"" + F(left + cw * c, "%.2f") + "\" y=\"" + F(y) + "\" width=\"" +
           F(cw + 0.3, "%.2f") + "\" height=\"" + std::to_string(row_h - 2) + "\" fill=\"" + fill +
           "\"/>";
    }
  }
  const double yb = kTop + row_h * rows.size() + 10;
  s += "<text x=\"" + F(left + pw / 2.0) + "\" y=\"" + F(yb + 30) +
       "\" text-anchor=\"middle\" font-size=\"11\">" + Escape(xl) + " (" + std::to_string(cols) +
       ")</text>";
  for (int i = 0; i <= 10; ++i) {
    const double u = i / 10.0;
    const int g = static_cast<int>(255 * (1 - u)), rr = static_cast<int>(255 - 100 * u);
    s += "<rect x=\"" + F(left + pw * 0.6 + 12.0 * i) + "\" y=\"" + F(yb) +
         "\" width=\"12\" height=\"10\" fill=\"rgb(" + std::to_string(rr) + "," +
         std::to_string(g) + "," + std::to_string(g) + ")\"/>";
  }
  s += "<text x=\"" + F(left + pw * 0.6 + 140) + "\" y=\"" + F(yb + 9) +
       "\" font-size=\"10\">0 .. " + F(vmax) + " " + Escape(value_label) + "</text>";
  return s + "</svg>";
}

}  // namespace rgmt::deploy::svg
