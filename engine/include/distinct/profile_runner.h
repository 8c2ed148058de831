// Who computes the distance-profile chunks of a recompute (paper Sec. 3.3; docs/mpi.md "Recompute
// over MPI"). `Database::recompute` plans the exact profiles of each scale as chunks and hands
// them to a ProfileRunner: this base class computes them here, on `ProfileOptions::threads`;
// `distinct-mpi` (cli/mpi/) gives its own runner that spreads the chunks over MPI ranks. The
// database stays with the caller's process: a runner only computes, and the recompute writes
// each chunk's rows to SQLite as the runner hands them back, in chunk order.
//
// Results do not depend on the runner: every chunk is one call of the kernel below with the
// same options (the chunk's own blocks, whatever rank or thread count computes it), and the
// kernel's values do not depend on its thread count. A runner must call `ready` for chunk c
// only after chunks 0..c are complete, on the thread that called it.
#pragma once

#include <cstddef>
#include <functional>
#include <span>
#include <vector>

#include "distinct/distinction.h"
#include "distinct/status.h"

namespace distinct {

// Chunk c of a from-scratch scale of m meshes: meshes [c * chunk, min(m, (c + 1) * chunk)).
struct SymmetricChunk {
  std::size_t begin = 0, end = 0;
};
std::vector<SymmetricChunk> symmetric_chunks(std::size_t meshes, std::size_t chunk);

// Computes chunk `c` of self_distance_profiles(set) into `prof` (set.rows() x set.meshes()):
// the rows of meshes [begin, end) at every mesh >= begin, and the rows of meshes >= end at
// the meshes [begin, end). Nothing else of `prof` is touched.
Status compute_symmetric_chunk(const DescriptorSet& set, SymmetricChunk c, const ProfileOptions& options,
                               std::span<float> prof);

// Computes one incremental chunk: the pairs of the meshes `members` (indices into `set`) with
// every mesh of `set`. out: members' rows x set.meshes(); back: set.rows() x members.size()
// (cross_distance_profiles of the members against the set). Both are resized.
Status compute_cross_chunk(const DescriptorSet& set, std::span<const std::size_t> members,
                           const ProfileOptions& options, std::vector<float>& out, std::vector<float>& back);

// One block of whole meshes of a set against an incremental chunk's members: writes the
// entries of compute_cross_chunk's `out` and `back` that belong to the block's meshes, with
// the same values (each is the smallest direct distance among a mesh's candidates, however
// the rows are blocked). `queries`: the members' rows, mesh after mesh, as compute_cross_chunk
// gathers them; `block`: the block's rows, its mesh j being mesh meshes[j] of the set, whose
// mesh offsets are `offsets`; out: queries.rows() x set meshes; back: set rows x member
// meshes. So a chunk can be computed from blocks streamed from storage, without holding the
// whole set (Database::recompute does so when one chunk covers an incremental run).
Status compute_cross_block(const DescriptorSet& queries, const DescriptorSet& block, std::span<const std::size_t> meshes,
                           std::span<const std::size_t> offsets, const ProfileOptions& options, std::span<float> out,
                           std::span<float> back);

class ProfileRunner {
 public:
  virtual ~ProfileRunner() = default;

  // From scratch: every chunk of `chunks` into `prof` (set.rows() x set.meshes(), as
  // compute_symmetric_chunk); ready(c) once chunks 0..c are all in `prof`. A chunk's ready may
  // hand its rows to another thread to store: the runner writes later chunks only into rows
  // of later meshes. An error from `ready` ends the run and is returned.
  virtual Status symmetric(const DescriptorSet& set, const std::vector<SymmetricChunk>& chunks,
                           const ProfileOptions& options, std::span<float> prof,
                           const std::function<Status(std::size_t chunk)>& ready);

  // Incremental: chunk c = compute_cross_chunk(set, members[c]); ready(c, out, back) in
  // chunk order (the spans live until ready returns).
  virtual Status cross(const DescriptorSet& set, const std::vector<std::vector<std::size_t>>& members,
                       const ProfileOptions& options,
                       const std::function<Status(std::size_t chunk, std::span<const float> out,
                                                  std::span<const float> back)>& ready);
};

}  // namespace distinct
