// The inspection history: a SQLite database that every run of `cadinspect inspect
// --history FILE` appends to, so a line's results can be queried over time.
//
//   runs(id INTEGER PRIMARY KEY, dataset TEXT, serial TEXT (NULL when none), time TEXT)
//   decisions(run_id -> runs.id, element TEXT, decision TEXT ('ok', 'nok',
//             'uninspectable'), matched_ratio REAL, similarity REAL,
//             inspectable_views INTEGER; one row per element and run)
//
// A run is appended in one transaction (BEGIN IMMEDIATE ... COMMIT): a reader sees the
// whole run or none of it, and a failure leaves the database as it was. Non-finite
// figures are stored as NULL and read back as NaN.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "cadinspect/inspect/assembly/assembly_inspection.h"

namespace cadinspect {

// Appends one run, creating the file and its tables when absent. InputError when the
// file is not a SQLite database; RuntimeError naming the file for any other failure
// (cannot open, locked too long, a constraint such as an element name twice in one
// result). On failure nothing of the run is written.
void AppendToHistory(const std::filesystem::path& db, const AssemblyInspectionResult& result,
                     const std::string& dataset_path, const std::string& serial, const std::string& timestamp);

struct HistoryDecision {
  std::string element;
  Decision decision = Decision::kUninspectable;
  double matched_ratio = 0;
  double similarity = 0;
  int inspectable_views = 0;
};

struct HistoryRow {  // one run
  std::int64_t run_id = 0;
  std::string dataset;
  std::string serial;  // empty when none was given
  std::string time;
  std::vector<HistoryDecision> decisions;  // in the order they were written
};

// Every run, oldest first. InputError when the file does not exist, is not a SQLite
// database or lacks the history tables.
std::vector<HistoryRow> ReadHistory(const std::filesystem::path& db);

}  // namespace cadinspect
