// The double-precision workspace, compiled once (data.hxx declares these extern).
#include "armopt/dynamics/data.hpp"

namespace armopt::dynamics {

template struct DataTpl<double>;
template void setParameters<double>(const Model&, DataTpl<double>&, const Eigen::VectorXd&, const Eigen::VectorXd&);
template void resetParameters<double>(const Model&, DataTpl<double>&);

}  // namespace armopt::dynamics
