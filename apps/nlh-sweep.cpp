// nlh-sweep: frequency response (steady states over Omega = w / wn) of a harvester given by flags.
#include "nlh_app/sweep.hpp"

int main(int argc, char** argv) { return nlh::app::sweep_main(argc, argv, /*over_frequency=*/true); }
