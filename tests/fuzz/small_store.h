// The small database fuzz targets start from (fuzz_store_blobs, fuzz_sql_functions): the
// built-in sphere, torus, box and cup in two classes ("kinds": round, square), 4 points at
// scales 0.5 and 1, an exact and an approximate run (so the FLANN indexes are stored). The
// OFF files are written into `dir`; any old `path` (and its -wal, -shm) is removed first.
// Calls die(step) when a step fails; returns the open database.
#pragma once

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "distinct/store.h"
#include "distinct/synth.h"

template <class Die>
std::unique_ptr<distinct::Database> make_small_store(const std::string& dir, const std::string& path, Die&& die) {
  using namespace distinct;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) die("mkdir " + dir + ": " + ec.message());
  for (const char* suffix : {"", "-wal", "-shm"}) std::remove((path + suffix).c_str());
  std::vector<std::string> files;
  for (const char* shape : {"sphere", "torus", "box", "cup"}) {
    files.push_back(dir + "/" + shape + ".off");
    if (!write_off(synth::example(shape).value(), files.back()).ok()) die("write " + files.back());
  }
  OpenOptions o;
  o.create = true;
  auto db = std::move(Database::open(path, o).value());
  IngestOptions in;
  in.points = 4;
  in.scales = std::vector<double>{0.5, 1.0};
  in.threads = 1;
  if (!db->ingest(files, in).ok()) die("ingest");
  Classification c = parse_class_list("sphere round\ntorus round\nbox square\ncup square\n", "kinds").value();
  if (!db->classify("kinds", c).ok()) die("classify");
  RecomputeOptions exact;
  exact.threads = 1;
  if (!db->recompute(exact).ok()) die("recompute");
  RecomputeOptions approx = exact;
  approx.approximate = true;
  approx.neighbors = 8;
  approx.checks = 16;
  if (!db->recompute(approx).ok()) die("recompute --approx");
  return db;
}
