// Parsing of list-valued command-line arguments ("128,128", "none", "3e-4,1e-3").
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace gladius::cli {

// "128,128" -> {128, 128}; "none" or "" -> {} (a linear model). Throws naming `flag`.
std::vector<int> parse_hidden(const std::string& text, const std::string& flag);
// "3e-4" or "3e-4,1e-3": positive finite numbers. Throws naming `flag`.
std::vector<float> parse_positive_list(const std::string& text, const std::string& flag);
// "0,0.5,1": finite numbers >= 0 (a stabiliser's grid, 0 being "off"). Throws naming `flag`.
std::vector<float> parse_nonnegative_list(const std::string& text, const std::string& flag);
// "auto,0,-10": each entry a finite number within a float's range, or "auto" (nullopt).
// Throws naming `flag`.
std::vector<std::optional<float>> parse_number_or_auto_list(const std::string& text,
                                                            const std::string& flag);

// "all" (0 .. replicas - 1) or distinct replica numbers "0,2,3" of `holder` (named in the
// message), each in [0, replicas). Throws naming `flag`.
std::vector<int> parse_replica_selection(const std::string& text, const std::string& flag,
                                         int replicas, const std::string& holder);

}  // namespace gladius::cli
