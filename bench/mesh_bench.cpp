// Mesh loading: loadMesh (Penumbra's PLY/OFF checks, the PLY rewrite, assimp, and the
// copy into a TriangleMesh) against assimp's ReadFile of the same file with the same
// post-processing flags, on the shared PLY meshes (ASCII bunny, binary dragon).
//
//   ./build/bench/bench_mesh --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// The difference is what Penumbra adds to assimp's load; for a PLY most of it is the
// record walk and rewrite of scenes/src/ply_data.h.
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

#include "penumbra/scenes/mesh.h"

namespace {

const char* const kFiles[] = {"stanford_bunny.ply", "stanford_dragon_100k.ply"};

std::filesystem::path meshPath(benchmark::State& state) {
  const std::filesystem::path p = std::filesystem::path(PENUMBRA_BENCH_MESH_DIR) / kFiles[state.range(0)];
  if (!std::filesystem::exists(p)) state.SkipWithError(("mesh not found: " + p.string()).c_str());
  return p;
}

void BM_LoadMesh(benchmark::State& state) {
  const auto p = meshPath(state);
  if (state.error_occurred()) return;
  for (auto _ : state) {
    const penumbra::LoadedMesh m = penumbra::loadMesh(p);
    benchmark::DoNotOptimize(m.mesh.positions.data());
  }
  state.SetLabel(kFiles[state.range(0)]);
}
BENCHMARK(BM_LoadMesh)->ArgName("file")->DenseRange(0, 1)->Unit(benchmark::kMillisecond);

void BM_AssimpReadFile(benchmark::State& state) {
  const auto p = meshPath(state);
  if (state.error_occurred()) return;
  for (auto _ : state) {
    Assimp::Importer importer;  // as loadMesh configures it
    importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
    const aiScene* s = importer.ReadFile(p.string(), aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                                         aiProcess_PreTransformVertices | aiProcess_SortByPType |
                                                         aiProcess_ValidateDataStructure);
    if (!s) {
      state.SkipWithError(importer.GetErrorString());
      return;
    }
    benchmark::DoNotOptimize(s->mMeshes);
  }
  state.SetLabel(kFiles[state.range(0)]);
}
BENCHMARK(BM_AssimpReadFile)->ArgName("file")->DenseRange(0, 1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
