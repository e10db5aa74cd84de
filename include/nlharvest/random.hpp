// nlharvest, random-vibration layer: stationary random drives given by a one-sided PSD
// (band-limited white, Kanai-Tajimi, a table, the Welch PSD of a record), their
// realisations by the spectral representation method, response statistics by Monte
// Carlo time integration, and Gaussian equivalent linearisation checked against it (Eigen).
#pragma once
#include "simulate.hpp"
#include "random/psd.hpp"
#include "random/realisation.hpp"
#include "random/estimate.hpp"
#include "random/monte_carlo.hpp"
#include "random/gauss_hermite.hpp"
#include "random/linearisation.hpp"
#include "random/comparison.hpp"
