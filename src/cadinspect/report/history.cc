#include "cadinspect/report/history.h"

#include <sqlite3.h>

#include <cmath>
#include <limits>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr const char* kSchema = R"(
CREATE TABLE IF NOT EXISTS runs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  dataset TEXT NOT NULL,
  serial TEXT,
  time TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS decisions (
  run_id INTEGER NOT NULL REFERENCES runs(id),
  element TEXT NOT NULL,
  decision TEXT NOT NULL CHECK (decision IN ('ok', 'nok', 'uninspectable')),
  matched_ratio REAL,
  similarity REAL,
  inspectable_views INTEGER NOT NULL,
  PRIMARY KEY (run_id, element)
);
)";

// Owns a connection; every failure names the file.
class Database {
 public:
  Database(const std::filesystem::path& path, int flags) : path_(path.string()) {
    const int rc = sqlite3_open_v2(path_.c_str(), &db_, flags, nullptr);
    if (rc != SQLITE_OK) {
      // SQLite hands out a connection even when opening fails; the destructor does not run
      // for a throwing constructor, so close it here (found by LeakSanitizer).
      const std::string message = db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
      sqlite3_close_v2(db_);
      db_ = nullptr;
      Throw(rc, "cannot open", message);
    }
    sqlite3_busy_timeout(db_, 5000);  // wait for another writer rather than fail at once
    sqlite3_extended_result_codes(db_, 1);
  }
  ~Database() { sqlite3_close_v2(db_); }
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  sqlite3* get() const { return db_; }

  void Exec(const char* sql, const char* what) {
    const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) Fail(rc, what);
  }

  [[noreturn]] void Fail(int rc, const std::string& what) const {
    Throw(rc, what, db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc));
  }

  [[noreturn]] void Throw(int rc, const std::string& what, const std::string& message) const {
    if ((rc & 0xff) == SQLITE_NOTADB) throw InputError(path_, "", "a SQLite database (" + message + ")");
    throw RuntimeError(path_ + ": history database: " + what + ": " + message);
  }

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
};

class Statement {
 public:
  Statement(Database& db, const char* sql) : db_(db) {
    const int rc = sqlite3_prepare_v2(db.get(), sql, -1, &statement_, nullptr);
    if (rc != SQLITE_OK) db.Fail(rc, "cannot prepare a statement");
  }
  ~Statement() { sqlite3_finalize(statement_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& Bind(int index, const std::string& text) {
    Check(sqlite3_bind_text(statement_, index, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT));
    return *this;
  }
  Statement& BindTextOrNull(int index, const std::string& text) {
    if (text.empty()) Check(sqlite3_bind_null(statement_, index));
    else Bind(index, text);
    return *this;
  }
  Statement& Bind(int index, double value) {
    Check(std::isfinite(value) ? sqlite3_bind_double(statement_, index, value) : sqlite3_bind_null(statement_, index));
    return *this;
  }
  Statement& Bind(int index, std::int64_t value) {
    Check(sqlite3_bind_int64(statement_, index, value));
    return *this;
  }
  // Runs a statement that returns no rows, then resets it for the next bindings.
  void Run(const char* what) {
    const int rc = sqlite3_step(statement_);
    sqlite3_reset(statement_);
    if (rc != SQLITE_DONE) db_.Fail(rc, what);
  }
  // Steps a query: true while there is a row.
  bool Next() {
    const int rc = sqlite3_step(statement_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) db_.Fail(rc, "cannot read");
    return false;
  }
  std::string Text(int column) const {
    const unsigned char* text = sqlite3_column_text(statement_, column);
    return text ? std::string(reinterpret_cast<const char*>(text), static_cast<std::size_t>(sqlite3_column_bytes(statement_, column)))
                : std::string();
  }
  double Real(int column) const {
    if (sqlite3_column_type(statement_, column) == SQLITE_NULL) return std::numeric_limits<double>::quiet_NaN();
    return sqlite3_column_double(statement_, column);
  }
  std::int64_t Int(int column) const { return sqlite3_column_int64(statement_, column); }

 private:
  void Check(int rc) {
    if (rc != SQLITE_OK) db_.Fail(rc, "cannot bind a value");
  }
  Database& db_;
  sqlite3_stmt* statement_ = nullptr;
};

}  // namespace

void AppendToHistory(const std::filesystem::path& db_path, const AssemblyInspectionResult& result,
                     const std::string& dataset_path, const std::string& serial, const std::string& timestamp) {
  Database db(db_path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  db.Exec("BEGIN IMMEDIATE", "cannot begin a transaction");
  try {
    db.Exec(kSchema, "cannot create the tables");
    {
      Statement run(db, "INSERT INTO runs (dataset, serial, time) VALUES (?1, ?2, ?3)");
      run.Bind(1, dataset_path).BindTextOrNull(2, serial).Bind(3, timestamp).Run("cannot insert the run");
    }
    const std::int64_t run_id = sqlite3_last_insert_rowid(db.get());
    Statement decision(db,
                       "INSERT INTO decisions (run_id, element, decision, matched_ratio, similarity, inspectable_views)"
                       " VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
    for (const ElementResult& element : result.elements) {
      decision.Bind(1, run_id)
          .Bind(2, element.name)
          .Bind(3, ToString(element.decision))
          .Bind(4, element.matched_ratio)
          .Bind(5, element.similarity)
          .Bind(6, static_cast<std::int64_t>(element.inspectable_views))
          .Run(("cannot insert the decision of element '" + element.name + "'").c_str());
    }
    db.Exec("COMMIT", "cannot commit");
  } catch (...) {
    // A failed COMMIT may have ended the transaction already; ROLLBACK then fails
    // harmlessly.
    if (!sqlite3_get_autocommit(db.get())) sqlite3_exec(db.get(), "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

std::vector<HistoryRow> ReadHistory(const std::filesystem::path& db_path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(db_path, ec))
    throw InputError(db_path.string(), "", "an existing SQLite history database");
  Database db(db_path, SQLITE_OPEN_READONLY);
  {
    Statement tables(db, "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name IN ('runs', 'decisions')");
    if (!tables.Next() || tables.Int(0) != 2)
      throw InputError(db_path.string(), "", "a cadinspect history database (tables runs and decisions)");
  }
  std::vector<HistoryRow> rows;
  {
    Statement runs(db, "SELECT id, dataset, serial, time FROM runs ORDER BY id");
    while (runs.Next()) {
      HistoryRow row;
      row.run_id = runs.Int(0);
      row.dataset = runs.Text(1);
      row.serial = runs.Text(2);
      row.time = runs.Text(3);
      rows.push_back(std::move(row));
    }
  }
  Statement decisions(db,
                      "SELECT run_id, element, decision, matched_ratio, similarity, inspectable_views FROM decisions"
                      " ORDER BY run_id, rowid");
  std::size_t r = 0;
  while (decisions.Next()) {
    const std::int64_t run_id = decisions.Int(0);
    while (r < rows.size() && rows[r].run_id < run_id) ++r;
    if (r == rows.size() || rows[r].run_id != run_id)
      throw InputError(db_path.string(), "decisions.run_id", "a run id of table runs, got " + std::to_string(run_id));
    HistoryDecision d;
    d.element = decisions.Text(1);
    const std::string decision = decisions.Text(2);
    if (decision == "ok") d.decision = Decision::kOk;
    else if (decision == "nok") d.decision = Decision::kNok;
    else if (decision == "uninspectable") d.decision = Decision::kUninspectable;
    else throw InputError(db_path.string(), "decisions.decision", "ok, nok or uninspectable, got '" + decision + "'");
    d.matched_ratio = decisions.Real(3);
    d.similarity = decisions.Real(4);
    d.inspectable_views = static_cast<int>(decisions.Int(5));
    rows[r].decisions.push_back(std::move(d));
  }
  return rows;
}

}  // namespace cadinspect
