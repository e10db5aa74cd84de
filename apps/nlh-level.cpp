// nlh-level: level curve (steady states over the base amplitude Y at one Omega) of a harvester given by flags.
#include "nlh_app/sweep.hpp"

int main(int argc, char** argv) { return nlh::app::sweep_main(argc, argv, /*over_frequency=*/false); }
