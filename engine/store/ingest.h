// Ingest's parts (internal to store/; the pipeline is store/ingest.cpp): what a worker hands
// the writer for one file, the inputs' helpers (ingest_inputs.cpp), and the writer of one mesh
// with its regions and descriptors (ingest_write.cpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "distinct/store.h"
#include "store/database_impl.h"
#include "store/sqlite.h"

namespace distinct::detail {

enum class Action { add, replace, describe_existing, duplicate, failed };

// One file's outcome, handed from a worker to the writer.
struct Prepared {
  std::string path, name;
  Action action = Action::failed;
  Status status;              // why it failed
  std::string note;           // for duplicates
  Mesh mesh;
  LoadReport load;
  SurfaceFrame frame;
  std::string hash;
  MeshDescriptors descriptors;
  double seconds = 0;
};


// Whether a directory entry is read as a mesh (its extension: .obj, .off, .ply, any case).
bool is_mesh_file(const std::filesystem::path& p);
// The content hash of a mesh's geometry (SHA-256 of its vertex and triangle arrays).
std::string hash_geometry(const Mesh& m);
// Scales as the parameter set's JSON list (17 significant digits).
std::string scales_json(const std::vector<double>& scales);
// The sampling an ingest uses: each option left unset comes from the base parameter set
// (store.h, IngestOptions). `sets` receives how many parameter sets the database has.
Result<DescribeOptions> sampling_for(const Connection& db, const IngestOptions& o, std::size_t& sets);
// The arguments as files: directories recursively (mesh extensions, sorted), files as given;
// what cannot be read goes to `failures`.
std::vector<std::string> expand_mesh_files(const std::vector<std::string>& paths, std::vector<IngestFailure>& failures);

// The writer of meshes into the store (the calling thread of an ingest, inside its
// transaction). write() decides again what to do with `p`, since another process may have
// stored, replaced or removed meshes since the snapshot the workers decided from, and returns
// the action taken (duplicate: nothing written).
class MeshWriter {
 public:
  MeshWriter(Database::Impl& impl, const IngestOptions& options);
  // ps: the parameter set; cf, cls: the classification and class to put an added mesh in (0: none).
  Action write(Prepared& p, std::int64_t ps, std::int64_t cf, std::int64_t cls);

 private:
  Database::Impl& impl_;
  const IngestOptions& o_;
  Statement insert_mesh_, update_mesh_, insert_region_, insert_desc_, upsert_run_, delete_regions_, by_name_, by_hash_,
      run_fresh_;
};

}  // namespace distinct::detail
