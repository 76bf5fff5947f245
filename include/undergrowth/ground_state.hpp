// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// GroundState: the public, stable per-cell state of a ground map, one byte per cell. It is the
/// encoding of OnlineGroundEstimator::cell_states() (and GroundGrid::cell_states()) and of the
/// `ground_state.tif` that `undergrowth run` writes (docs/outputs.md); other bindings reuse it.
/// The values never change meaning; new states, if any, get new values.
///
/// Contract, on a map and its height() of the same geometry:
/// - unknown (0) exactly where the height is NaN;
/// - measured (1) only where the cell has observations of its own now (observation_count() > 0);
/// - bridged (2) and frozen (3) only where it has none.

#include <cstdint>

#include "undergrowth/ground/cell_states.hpp"

namespace undergrowth {

enum class GroundState : std::uint8_t {
  /// No estimate (height NaN): no data within bridge_radius, or waiting for initialisation.
  kUnknown = 0,
  /// The cell has observations of its own (within the horizon) and an estimate.
  kMeasured = 1,
  /// No observations of its own, but data around it (between data on two sides with
  /// GroundGridParams::bridge_between_data, within bridge_radius): its estimate is filled in from
  /// the neighbours by the smoothing prior, never past the edge of the data.
  kBridged = 2,
  /// Its data (its own, or for a bridged cell its neighbours') expired or left the window: the
  /// last estimate is kept, no longer resampled.
  kFrozen = 3,
};

/// The largest value a GroundState takes (values are 0 ... kGroundStateMax).
inline constexpr std::uint8_t kGroundStateMax = 3;

/// The public state of a sampler cell state: pending (waiting for its initialisation, no estimate
/// yet) is unknown; observed is measured; bridged and frozen are themselves.
constexpr GroundState to_ground_state(CellState s) noexcept {
  switch (s) {
    case CellState::kObserved:
      return GroundState::kMeasured;
    case CellState::kBridged:
      return GroundState::kBridged;
    case CellState::kFrozen:
      return GroundState::kFrozen;
    case CellState::kUnknown:
    case CellState::kPending:
      break;
  }
  return GroundState::kUnknown;
}

}  // namespace undergrowth
