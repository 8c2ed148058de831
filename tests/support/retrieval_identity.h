// What a user runs is what eval measured (issue 39): the default query (RetrievalQuery{}) of a
// stored mesh ranks the database exactly as the default evaluation's row of distinction,
// K = 3, paper protocol (the stored scores, the query included in them, as a query sees them).
#pragma once

#include <doctest/doctest.h>

#include <algorithm>
#include <numeric>
#include <string>

#include "distinct/store.h"

namespace distinct::test {

// For `probes` queries spread over the evaluation's: the same meshes in the same order (ties
// by index, as both rank), the same distances up to float rounding.
inline void check_default_query_is_eval_row(Database& db, std::size_t probes, const std::string& classification = "") {
  EvaluationOptions o;
  o.classification = classification;
  o.methods = {Selection::distinction};
  o.ks = {RetrievalQuery{}.k};
  o.protocols = {Protocol::paper};
  o.keep_distances = true;
  const EvaluationReport rep = db.evaluate(o).value();
  REQUIRE(rep.rows.size() == 1);
  const EvaluationRow& row = rep.rows[0];
  const std::size_t n = rep.names.size();
  REQUIRE(row.distances.size() == n * n);
  RetrievalQuery q;
  q.classification = classification;
  q.top = 0;
  const PreparedRetrieval prepared = db.prepare_retrieval(q).value();
  for (std::size_t k = 0; k < probes; ++k) {
    const std::size_t qi = rep.query_index[k * rep.query_index.size() / probes];
    const float* d = row.distances.data() + qi * n;
    std::vector<std::size_t> order;
    for (std::size_t t = 0; t < n; ++t)
      if (t != qi) order.push_back(t);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return d[a] < d[b]; });
    for (const RetrievalReport& got : {db.retrieve(rep.names[qi], q).value(), db.retrieve(rep.names[qi], prepared).value()}) {
      REQUIRE(got.results.size() == order.size());
      std::size_t same = 0;
      for (std::size_t j = 0; j < order.size(); ++j) same += got.results[j].mesh == rep.names[order[j]];
      INFO("query " << rep.names[qi]);
      CHECK(same == order.size());
      for (std::size_t j = 0; j < order.size(); ++j)
        CHECK(got.results[j].cost == doctest::Approx(d[order[j]]).epsilon(1e-5));
    }
  }
}

}  // namespace distinct::test
