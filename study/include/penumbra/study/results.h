// A study's results: one row per (cell, light), assembled from the stored cells,
// and what the report shows besides: the study's tables and claims, evaluated.
#pragma once

#include <nlohmann/json.hpp>

#include "penumbra/study/plan.h"
#include "penumbra/study/runner.h"
#include "penumbra/study/store.h"

namespace penumbra {

/// Rows in plan order. Columns: identification (study, scene, frame, algorithm,
/// algo, params, one per sweep axis, light, light_name), the metrics of
/// resultsMetricColumns(), counter.<name> for every algorithm counter, provenance
/// (threads, repeat, git_revision, scene_hash, visibility_hash, key). temporal_instability is
/// computed here, between consecutive frames of a series (same scene, algorithm
/// label and sweep values), from the stored visibility buffers; the seconds spent
/// computing it (not reading the buffers) are added to `*metricSeconds` when given.
ResultsTable aggregateResults(const StudyPlan& plan, StudyStore& store, double* metricSeconds = nullptr);

/// The value of a metric for `selector` on `scene`: the mean over the matching
/// rows (every frame, light and unfixed sweep value) that have it; nullopt if none.
std::optional<double> selectMetric(const ResultsTable& table, const CellSelector& selector, const std::string& scene,
                                   const std::string& metric);

/// results.json: study, machine-independent provenance, columns, rows, the
/// evaluated claims and tables.
nlohmann::json resultsJson(const StudyPlan& plan, const ResultsTable& table);

}  // namespace penumbra
