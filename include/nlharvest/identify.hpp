// nlharvest, identification layer: records and tables, preprocessing, the identified
// model, equation-error and output-error fits, the residual surface, the loop that
// adds what the data asks for, reports, and the virtual rig that makes test records.
#pragma once
#include "simulate.hpp"
#include "table.hpp"
#include "identify/record.hpp"
#include "identify/preprocess.hpp"
#include "identify/model.hpp"
#include "identify/least_squares.hpp"
#include "identify/dataset.hpp"
#include "identify/equation_error.hpp"
#include "identify/nonlinear_starts.hpp"
#include "identify/output_error.hpp"
#include "identify/residual_surface.hpp"
#include "identify/diagnose.hpp"
#include "identify/loop.hpp"
#include "identify/report.hpp"
#include "identify/virtual_rig.hpp"
