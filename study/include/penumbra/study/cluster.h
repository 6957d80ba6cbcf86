// Running a study as Slurm job arrays (docs/cluster.md).
//
// Three jobs, each depending on the previous one (--dependency=afterok):
//   truths.sbatch  an array of shards computing the ground truths (stage truths)
//   cells.sbatch   an array of shards computing the cells (stage cells)
//   report.sbatch  one task: `penumbra study ... --reuse-only`, which aggregates the
//                  stored cells into results.csv/json and builds the report
// Every task runs the same `penumbra` binary on the same study file and output
// directory, on a filesystem every node shares. Cells and truths are content-keyed
// and written atomically, so tasks are idempotent: a failed or preempted array is
// retried by submitting the same script again, and finished work is never redone.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "penumbra/study/plan.h"

namespace penumbra {

struct SlurmRequest {
  std::filesystem::path study;      // the resolved study file (absolute in the scripts)
  std::filesystem::path out;        // the output directory
  double scale = 1.0;
  int shards = 4;                   // array size of each stage (capped at its number of items)
  std::string sbatchArgs;           // extra arguments for every sbatch call (--partition=..., --time=...)
  bool submit = true;               // false: only write the scripts
  std::filesystem::path program;    // the penumbra binary (default: this process's executable)
};

struct SlurmJobs {
  std::filesystem::path dir;        // OUT/slurm
  std::vector<std::filesystem::path> scripts;  // truths, cells, report
  std::vector<std::string> jobIds;  // when submitted, in the same order
};

/// Writes OUT/slurm/{truths,cells,report}.sbatch (and logs/), and submits them with
/// sbatch unless `submit` is false. Throws InputError when sbatch is missing or
/// refuses a job (its message included).
SlurmJobs submitSlurm(const StudyPlan& plan, const SlurmRequest& request);

}  // namespace penumbra
