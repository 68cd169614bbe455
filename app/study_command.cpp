// `gaitsynth study --spec S.json --out cells.csv [--threads N] [--results DIR]`: a design study
// (docs/studies.md) run in this process on threads, each cell warm-started from a finished
// neighbour as the server's workers do; a progress bar on a terminal.
// `gaitsynth study --replay R.json [--out R2.json]`: the optimization a stored result records
// (its robot, limits, friction, solver, speed and, for a study cell, its warm start) run again.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <thread>

#include "app/commands.hpp"
#include "app/json_file.hpp"
#include "engine/io/documents.hpp"
#include "engine/io/study_document.hpp"

namespace gaitsynth::app {

namespace {

using io::json;

struct StudyArgs {
  std::string spec, out, replay, results;
  int threads = 0;
};

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << text;
}

std::optional<Parameters> warm_start_of(const json& result) {
  if (!result.contains("study") || !result["study"].is_object()) return std::nullopt;
  const json& warm = result["study"].value("warm_start", json(nullptr));
  if (!warm.is_object() || !warm.contains("parameters")) return std::nullopt;
  json p = warm["parameters"];
  p["schema"] = io::kParametersSchema;
  return io::parameters_from_json(p, "study.warm_start.parameters");
}

int replay(const StudyArgs& a) {
  const json doc = read_json_file(a.replay, "--replay");
  io::StoredGait stored;
  std::optional<Parameters> warm;
  try {
    stored = io::result_from_json(doc);
    warm = warm_start_of(doc);
  } catch (const io::DocumentError& e) {
    throw CLI::ValidationError("--replay", e.what());
  } catch (const json::exception& e) {
    throw CLI::ValidationError("--replay", std::string("not a result document: ") + e.what());
  }
  const OptimizeResult r = io::optimize_cell(stored.request, warm);
  json out = io::result_to_json(stored.request, r);
  if (doc.contains("study")) out["study"] = doc["study"];
  char line[200];
  std::snprintf(line, sizeof line, "speed %.3f m/s  criterion %.17g N^2 m s  feasible %s  warm start %s", stored.request.speed,
                r.criterion, r.feasible ? "yes" : "no", warm ? "yes" : "no");
  std::cout << line << "\n";
  if (!a.out.empty()) write_file(a.out, out.dump(2) + "\n");
  return r.feasible ? kExitOk : kExitNotFeasible;
}

// The bar on stderr, redrawn in place; nothing when stderr is not a terminal.
void draw_bar(long done, long total, long feasible, double elapsed_s) {
  constexpr int kWidth = 30;
  const int filled = total ? static_cast<int>(kWidth * done / total) : kWidth;
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(kWidth, '.');
  char eta[32] = "";
  if (done > 0 && done < total) std::snprintf(eta, sizeof eta, ", ETA %.0f s", elapsed_s / static_cast<double>(done) * static_cast<double>(total - done));
  std::fprintf(stderr, "\r[%s] %ld/%ld cells, %ld feasible%s   ", bar.c_str(), done, total, feasible, eta);
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

int run_study(const StudyArgs& a) {
  const json doc = read_json_file(a.spec, "--spec");
  io::StudySpec spec;
  try {
    spec = io::study_spec_from_json(doc);
  } catch (const io::StudySpecError& e) {
    throw CLI::ValidationError("--spec", e.what());
  }
  const std::vector<io::StudyCell> cells = io::study_cells(spec);
  const std::vector<int> shape = spec.shape();
  const long total = static_cast<long>(cells.size());
  if (!a.results.empty()) std::filesystem::create_directories(a.results);

  std::mutex lock;
  std::vector<std::optional<OptimizeResult>> results(cells.size());
  std::vector<std::string> failures(cells.size());
  std::atomic<long> next{0};
  long done = 0, feasible = 0;
  const bool bar = isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  const auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };

  const auto worker = [&] {
    for (long i = next++; i < total; i = next++) {
      const io::StudyCell& c = cells[static_cast<std::size_t>(i)];
      // the first feasible finished neighbour, as a server's worker chooses it
      std::optional<Parameters> warm;
      json warm_doc = nullptr;
      {
        std::lock_guard guard(lock);
        for (int n : io::neighbour_cells(c.grid, shape)) {
          const auto& r = results[static_cast<std::size_t>(n)];
          if (r && r->feasible) {
            warm = r->parameters;
            warm_doc = {{"cell", n}, {"parameters", io::parameters_to_json(r->parameters)}};
            warm_doc["parameters"].erase("schema");
            break;
          }
        }
      }
      OptimizeRequest request;
      OptimizeResult r;
      try {
        request = io::cell_request(spec, c);
        r = io::optimize_cell(request, warm);
      } catch (const std::exception& e) {
        std::lock_guard guard(lock);
        failures[static_cast<std::size_t>(i)] = e.what();
        ++done;
        if (bar) draw_bar(done, total, feasible, seconds());
        continue;
      }
      if (!a.results.empty()) {
        json out = io::result_to_json(request, r);
        out["study"] = {{"index", c.index}, {"warm_start", warm_doc}};
        write_file((std::filesystem::path(a.results) / ("cell-" + std::to_string(c.index) + ".json")).string(), out.dump() + "\n");
      }
      std::lock_guard guard(lock);
      results[static_cast<std::size_t>(i)] = r;
      ++done;
      feasible += r.feasible ? 1 : 0;
      if (bar) draw_bar(done, total, feasible, seconds());
    }
  };
  const int threads = a.threads > 0 ? a.threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();

  std::vector<std::string> fields;
  for (const io::StudyAxis& axis : spec.axes) fields.push_back(axis.field);
  std::vector<io::StudyCellRow> rows;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    io::StudyCellRow row;
    row.index = cells[i].index;
    row.values = cells[i].values;
    row.speed = cells[i].speed;
    if (results[i]) {
      const OptimizeResult& r = *results[i];
      row.status = "succeeded";
      row.has_result = true;
      row.feasible = r.feasible;
      row.criterion = r.criterion;
      row.step_length = r.parameters[kStepLength];
      row.ss_duration = r.ss_duration;
      row.ds_duration = r.ds_duration;
      row.elapsed_s = r.elapsed_s;
      row.limiting_constraint = r.limiting_constraint;
    } else {
      row.status = "failed";
      std::cerr << "gaitsynth: cell " << i << " failed: " << failures[i] << "\n";
    }
    rows.push_back(std::move(row));
  }
  const std::string csv = io::study_cells_csv(fields, rows);
  if (a.out.empty()) std::cout << csv;
  else write_file(a.out, csv);
  std::fprintf(stderr, "%ld cells, %ld feasible, %.1f s on %d threads\n", total, feasible, seconds(), threads);
  return feasible == total ? kExitOk : kExitNotFeasible;
}

}  // namespace

void register_study_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<StudyArgs>();
  CLI::App* cmd = app.add_subcommand("study", "a design study (robot variants x speeds) in this process, or --replay one cell");
  CLI::Option* spec = cmd->add_option("--spec", a->spec, "study document (docs/studies.md §1)");
  CLI::Option* replay_opt = cmd->add_option("--replay", a->replay, "re-run the optimization a result document records");
  cmd->add_option("--out", a->out, "cells CSV (with --spec; default standard output) or result document (with --replay)");
  cmd->add_option("--threads", a->threads, "optimizations at once (default: one per core)")->check(CLI::Range(1, 256));
  cmd->add_option("--results", a->results, "write each cell's gaitsynth.result/1 document into this directory");
  spec->excludes(replay_opt);
  cmd->callback([a, spec, replay_opt, &action] {
    if (!*spec && !*replay_opt) throw CLI::RequiredError("--spec or --replay");
    action = [a] { return a->replay.empty() ? run_study(*a) : replay(*a); };
  });
}

}  // namespace gaitsynth::app
