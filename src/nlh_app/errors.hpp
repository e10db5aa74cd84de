// Input errors of the apps: one line naming the file, line and column (or the flag).
#pragma once
#include <nlharvest/table.hpp>

namespace nlh::app {

using nlh::InputError;
using nlh::input_error;

}  // namespace nlh::app
