// Tables of the H3.6M benchmark: markdown for people, JSON for scripts.
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "stylecast/eval/h36m_eval.hpp"

namespace stylecast::eval {
namespace {

constexpr double kNone = std::numeric_limits<double>::quiet_NaN();

std::string cell(double value) {
  if (!std::isfinite(value)) return "-";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.2f", value);
  return buffer;
}

std::string row(const std::string& label, const std::array<double, 5>& values) {
  std::string out = "| " + label;
  for (double v : values) out += " | " + cell(v);
  return out + " |\n";
}

std::string join(const std::vector<std::string>& items, const char* separator) {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : separator) + s;
  return out;
}

}  // namespace

const std::vector<H36mReferenceRow>& h36m_reference_rows() {
  // PROTOCOLS.md §1, Table I of the paper: 8 SRNN windows, radians.
  static const std::vector<H36mReferenceRow> rows = {
      {"zero-velocity", "walking", {0.39, 0.68, 0.99, 1.15, 1.32}},
      {"zero-velocity", "eating", {0.27, 0.48, 0.73, 0.86, 1.38}},
      {"zero-velocity", "smoking", {0.26, 0.48, 0.97, 0.95, 1.69}},
      {"zero-velocity", "discussion", {0.31, 0.67, 0.94, 1.04, kNone}},
      {"Residual sup. (Martinez 2017)", "walking", {0.28, 0.49, 0.72, kNone, kNone}},
      {"Residual sup. (Martinez 2017)", "eating", {0.23, 0.39, 0.62, kNone, kNone}},
      {"Residual sup. (Martinez 2017)", "smoking", {0.33, 0.61, 1.05, kNone, kNone}},
      {"Residual sup. (Martinez 2017)", "discussion", {0.31, 0.68, 1.01, kNone, kNone}},
      {"ConvSeq2Seq (Li 2018)", "walking", {0.33, 0.54, 0.68, kNone, 0.92}},
      {"ConvSeq2Seq (Li 2018)", "eating", {0.22, 0.36, 0.58, kNone, 1.24}},
      {"ConvSeq2Seq (Li 2018)", "smoking", {0.26, 0.49, 0.96, kNone, 1.62}},
      {"ConvSeq2Seq (Li 2018)", "discussion", {0.32, 0.67, 0.94, kNone, 1.86}},
      {"the paper (Sun et al.)", "walking", {0.23, 0.34, 0.55, kNone, 0.71}},
      {"the paper (Sun et al.)", "eating", {0.17, 0.32, 0.55, kNone, 1.15}},
      {"the paper (Sun et al.)", "smoking", {0.25, 0.46, 0.88, kNone, 1.65}},
      {"the paper (Sun et al.)", "discussion", {0.30, 0.58, 0.83, kNone, 1.81}},
      {"History Repeats Itself (Mao 2020)", "walking", {0.18, 0.30, 0.46, 0.51, 0.64}},
      {"History Repeats Itself (Mao 2020)", "eating", {0.16, 0.29, 0.49, 0.60, 1.11}},
      {"History Repeats Itself (Mao 2020)", "smoking", {0.22, 0.42, 0.86, 0.80, 1.58}},
      {"History Repeats Itself (Mao 2020)", "discussion", {0.20, 0.52, 0.78, 0.87, 1.72}},
  };
  return rows;
}

std::string format_markdown(const H36mEvalTable& table, bool with_reference) {
  std::ostringstream os;
  os << "### H3.6M Euler-angle error (rad), " << table.method << ", " << table.window_count
     << (table.window_count == data::kSrnnWindowCount ? " SRNN windows" : " windows") << " (seed " << table.seed
     << ")\n\n";
  os << "| action |";
  for (int ms : kH36mReportMs) os << " " << ms << " ms |";
  os << "\n|---|";
  for (std::size_t i = 0; i < kH36mReportMs.size(); ++i) os << "---:|";
  os << "\n";
  // The published figures are 8-window ones: beside a 256-window table they would mislead.
  const bool references = with_reference && table.window_count == data::kSrnnWindowCount;
  for (const H36mActionResult& a : table.actions) {
    os << row(a.action, a.at_report_frames());
    if (!references) continue;
    for (const H36mReferenceRow& ref : h36m_reference_rows())
      if (ref.action == a.action) os << row("&nbsp;&nbsp;*ref: " + ref.method + "*", ref.error);
  }
  if (!table.actions.empty())
    os << row("**mean (" + std::to_string(table.actions.size()) + " actions)**", table.mean_over_actions());
  if (!table.missing_actions.empty()) {
    os << "\nNot evaluated, S5 files absent: " << join(table.missing_actions, ", ");
    if (!table.missing_files.empty()) os << " (missing " << join(table.missing_files, " ") << ")";
    os << ".\n";
  }
  if (!table.note.empty()) os << "\n" << table.note << "\n";
  return os.str();
}

std::string to_json(const std::vector<H36mEvalTable>& tables) {
  nlohmann::ordered_json root;
  root["benchmark"] = "h36m-euler";
  root["unit"] = "rad";
  root["horizons_ms"] = kH36mReportMs;
  root["report_frames"] = kH36mReportFrames;
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  auto at_horizons = [](const std::array<double, 5>& values) {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    // NaN has no JSON form: absent horizons are null.
    for (std::size_t i = 0; i < values.size(); ++i)
      j[std::to_string(kH36mReportMs[i])] = std::isfinite(values[i]) ? nlohmann::ordered_json(values[i]) : nlohmann::ordered_json();
    return j;
  };
  for (const H36mEvalTable& t : tables) {
    nlohmann::ordered_json jt;
    jt["method"] = t.method;
    jt["windows"] = t.window_count;
    jt["seed"] = t.seed;
    jt["actions"] = nlohmann::ordered_json::object();
    for (const H36mActionResult& a : t.actions) {
      nlohmann::ordered_json ja = at_horizons(a.at_report_frames());
      ja["per_frame"] = std::vector<double>(a.mean_error.data(), a.mean_error.data() + a.mean_error.size());
      ja["windows"] = a.window_count;
      jt["actions"][a.action] = ja;
    }
    jt["mean"] = at_horizons(t.mean_over_actions());
    jt["missing_actions"] = t.missing_actions;
    jt["missing_files"] = t.missing_files;
    jt["note"] = t.note;
    list.push_back(jt);
  }
  root["tables"] = list;
  return root.dump(2) + "\n";
}

}  // namespace stylecast::eval
