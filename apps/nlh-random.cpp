// nlh-random: response statistics of a harvester under stationary random base acceleration.
#include "nlh_app/random_app.hpp"

int main(int argc, char** argv) { return nlh::app::random_main(argc, argv); }
