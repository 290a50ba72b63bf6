// The energy-consistent H_S of a material, model and spacing, computed once per process and
// kept (docs/theory.md §5): a John-Shah sweep or an ensemble builds many simulations of one
// material, and each calibration is a band-cell path of 0.02-0.7 s.
#pragma once
#include <array>

#include "engine/model/band_cell.hpp"
#include "engine/model/material.hpp"

namespace lpm {

// energy_consistent_H_S (normal zero: a band along a lattice axis) or, for another lattice
// normal, energy_consistent_H_S_oriented; the same value for the same arguments, computed
// on the first call. Thread-safe.
double cached_energy_H_S(const Material& material, Model model, double spacing,
                         const std::array<int, 3>& normal = {0, 0, 0});
// regularization = "isotropic": the energy-consistent H_S along an axis and along the
// lattice diagonal, and in 3D across the (110) face diagonal's planes too. Throws when the
// axis has no H_S; an orientation without one takes the axis value (OrientedH_S::fallback).
OrientedH_S cached_oriented_H_S(const Material& material, Model model, double spacing);

}  // namespace lpm
