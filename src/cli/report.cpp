// The HTML report: the page's layout around the embedded assets (report_assets.inc).
#include "report.hpp"

#include <chrono>
#include <ctime>

#include "gmapp/core/config.hpp"
#include "gmapp/core/error.hpp"

#if defined(GMAPP_WITH_REPORT)
#include "report_assets.inc"
#endif

namespace gmapp::cli {

namespace {
// Text inside <script> and <title>: "</" would end the script, so it is written "<\/" (the same
// string to JSON and to JavaScript); & and < in the title are escaped.
std::string in_script(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    out += s[i];
    if (s[i] == '<' && i + 1 < s.size() && s[i + 1] == '/') out += '\\';
  }
  return out;
}
std::string html_text(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '<' ? std::string("&lt;") : c == '&' ? std::string("&amp;") : std::string(1, c);
  return out;
}
}  // namespace

void check_report_available() {
#if !defined(GMAPP_WITH_REPORT)
  throw Error("--report: this build has no HTML report (install Debian's libjs-three and libjs-chart.js and configure again)");
#endif
}

std::string report_html(const nlohmann::json& data_in) {
  check_report_available();
  nlohmann::json data = data_in;
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  if (!data.contains("generated")) data["generated"] = stamp;
  data["version"] =
      std::to_string(GMAPP_VERSION_MAJOR) + "." + std::to_string(GMAPP_VERSION_MINOR) + "." + std::to_string(GMAPP_VERSION_PATCH);
  const std::string title = data.value("title", std::string("gmapp report"));
  std::string html;
#if defined(GMAPP_WITH_REPORT)
  html += "<!doctype html><html><head><meta charset=\"utf-8\"><title>" + html_text(title) + "</title><style>";
  html += kReportCss;
  html += "</style></head>\n<body><div id=\"gmapp-report\"></div>\n<script type=\"application/json\" id=\"gmapp-data\">";
  html += in_script(data.dump());
  html += "</script>\n<script>";
  html += kThreeJs;
  html += "</script>\n<script>";
  html += kChartJs;
  html += "</script>\n<script>";
  html += kReportJs;
  html += "</script>\n</body></html>\n";
#endif
  return html;
}

}  // namespace gmapp::cli
