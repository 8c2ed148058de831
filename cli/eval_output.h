// What `distinct eval` prints and writes from an EvaluationReport: the table (Table I's
// layout, the plain rows beside distinction), the paired comparisons, JSON, and the files of
// --out (pr.csv, pr.png, table.csv, oracle_scales.csv) and --matrix.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "distinct/store.h"
#include "output.h"

namespace distinct::cli {

// Says on stderr when the descriptors are mapped by a learned projection, and how many of the
// queries it was learned on (docs/learned-metric.md).
void note_projection(Database& db, const std::string& classification, std::int64_t parameter_set);

// The rows, statistics in percent (random with its spread over seeds), each plain row after
// the rows of its K and protocol's distinction.
Table eval_table(const EvaluationReport& r);
// The comparisons: mean difference in points [95% bootstrap interval].
Table paired_table(const EvaluationReport& r);

void print_eval_json(std::ostream& out, const EvaluationReport& r);
void print_eval_text(std::ostream& out, const EvaluationReport& r, const Table& t, std::size_t resamples);

// --out DIR (created if absent); false (said on stderr) on failure.
bool write_eval_out(const std::string& dir, const EvaluationReport& r, const std::vector<Protocol>& protocols, const Table& t);
// --matrix PREFIX: PREFIX.names.txt and one PREFIX.<method>.K<k>.<protocol>.f32 per row.
bool write_eval_matrices(const std::string& prefix, const EvaluationReport& r);

}  // namespace distinct::cli
