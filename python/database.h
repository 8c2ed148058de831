// distinct.Database: the Python object over one Database (distinct/store.h). Its methods are
// in database_reads.cpp (what the store holds) and database_work.cpp (ingest, classify,
// recompute, evaluate, retrieve, ...).
#pragma once

#include "support.h"

namespace distinct::python {

// One Python object may be shared by threads while Database is not thread-safe, so calls on
// one object run one at a time: each takes the object's mutex, waiting for it with the GIL
// released (the thread that holds the mutex may need the GIL to finish), and checks that the
// database is open while holding both, before any work without the GIL. Python-side
// conversions that may run user code (os.fspath, numpy's __array__) happen before the mutex
// is taken, so nothing under it can call back into this object. close() takes the mutex too:
// it waits for a running call, and a call after it raises InvalidArgumentError.
class PyDatabase {
 public:
  explicit PyDatabase(std::unique_ptr<Database> db) : db_(std::move(db)) {}

  // Holds the object's mutex for one call; `db` is the open database (raises if closed).
  class Call {
   public:
    explicit Call(PyDatabase& self) : lock_(self.mu_, std::defer_lock) {
      {
        py::gil_scoped_release unlocked;
        lock_.lock();
      }
      if (!self.db_) raise(Status(ErrorCode::invalid_argument, "the database is closed"));
      db_ = self.db_.get();
    }
    Database& db() const { return *db_; }

   private:
    std::unique_lock<std::mutex> lock_;
    Database* db_ = nullptr;
  };

  void close();
  bool closed() const { return !open_; }
  std::string path() { return Call(*this).db().path(); }

  py::list meshes();

  py::tuple mesh(const std::string& name);

  py::dict regions(const std::string& name, std::int64_t parameter_set);

  py::array_t<float> descriptors(const std::string& name, std::optional<double> scale, std::int64_t parameter_set);

  py::tuple scale_descriptors(double scale, std::int64_t parameter_set);

  static ScoreQuery score_query(double scale, const std::string& measure, const std::string& classification,
                                const std::string& method, bool allow_stale, std::int64_t parameter_set);

  py::array_t<double> region_scores(const std::string& name, double scale, const std::string& measure,
                                    const std::string& classification, bool allow_stale, const std::string& method,
                                    std::int64_t parameter_set);

  py::dict run_of(const std::string& name, double scale, const std::string& measure, const std::string& classification,
                  bool allow_stale, const std::string& method, std::int64_t parameter_set);

  py::tuple score_range(double scale, double lower, double upper, const std::string& measure,
                        const std::string& classification, bool allow_stale, const std::string& method,
                        std::int64_t parameter_set);

  py::array_t<float> vertex_map(const std::string& name, double scale, const std::string& measure,
                                const std::string& classification, bool allow_stale, const std::string& method,
                                std::int64_t parameter_set);

  py::list query(const std::string& sql);

  py::dict ingest(const std::vector<std::string>& paths, std::optional<std::uint32_t> points, std::optional<std::uint64_t> seed,
                  std::optional<std::vector<double>> scales, unsigned threads, const std::string& projection);
  py::dict learn_projection(const std::string& out, const std::string& classification, std::size_t samples, double ridge,
                            std::size_t rank, std::uint64_t seed, unsigned threads);
  py::dict projection_use(const std::string& classification, std::int64_t parameter_set);


  py::dict classify(const std::string& name, const py::object& source);

  void relabel(const std::string& classification, const std::string& mesh, const std::string& cls, bool create);

  std::size_t remove(const std::vector<std::string>& names);

  // index: "kmeans" (FLANN, the default) or "ivfpq" (faiss), for approx=True.
  py::dict recompute(const std::string& classification, bool approx, std::size_t neighbors, int checks, const std::string& measure,
                     bool store_vertex_maps, unsigned threads, std::int64_t parameter_set, const std::string& index);

  // Leave-one-out retrieval (`distinct eval`), with eval's defaults: the rows of `eval --json`
  // (statistics in percent, unrounded).
  py::list evaluate(const std::vector<std::string>& methods, const std::vector<std::size_t>& ks, const std::string& protocol,
                    const std::string& classification, std::size_t seeds, bool plain);
  // The same with the plain pass and the paired comparisons, as `distinct eval` prints them.
  py::dict evaluation(const std::vector<std::string>& methods, const std::vector<std::size_t>& ks, const std::string& protocol,
                      const std::string& classification, std::size_t seeds, bool plain, bool against_plain,
                      std::size_t resamples);

  py::list retrieve(const py::object& what, std::size_t k, std::size_t top, const std::string& classification,
                    bool allow_stale, bool plain);

 private:
  EvaluationReport run_evaluation(const std::vector<std::string>& methods, const std::vector<std::size_t>& ks,
                                  const std::string& protocol, const std::string& classification, std::size_t seeds,
                                  bool plain, bool against_plain, std::size_t resamples);
  std::mutex mu_;
  std::unique_ptr<Database> db_;  // empty once closed (read and reset only under mu_)
  std::atomic<bool> open_{true};
};

}  // namespace distinct::python
