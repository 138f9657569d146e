#pragma once
// What output files record about how they were made.
#include <string>

namespace biscale {

/// The current time, UTC, as ISO 8601 ("2026-12-13T10:29:09Z").
std::string utc_timestamp();

}  // namespace biscale
