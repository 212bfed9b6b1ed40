// The self-contained HTML report (docs/report.md): three.js, Chart.js and the report's own script
// inline, with the data as a JSON block, so that the file opens without a network.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace gmapp::cli {

/// Throws gmapp::Error where this build has no report (built without Debian's libjs-three and
/// libjs-chart.js).
void check_report_available();
/// The page for `data` ({"kind": "plan" | "bench", "title", "trace", "bench", ...}; docs/report.md).
std::string report_html(const nlohmann::json& data);

}  // namespace gmapp::cli
