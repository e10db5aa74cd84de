// RAII wrapper of SUNDIALS CVODE (BDF, dense direct linear solver, analytic
// Jacobian, rootfinding), templated on the problem so the right-hand side is
// called without type erasure. A Problem provides
//   void rhs(double t, const double* y, double* ydot);
//   void jacobian(double t, const double* y, double* J);   // column-major n x n
//   void roots(double t, const double* y, double* g);      // root_count() values
// One Cvode object is re-used across runs and sweep points via reinit().
#pragma once
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_version.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>
#include <utility>

namespace nlh {

/// A CVODE failure; says which flag, at what time, and what to try.
struct IntegrationError : std::runtime_error {
  int flag;
  double t;
  IntegrationError(int f, double time, const std::string& what) : std::runtime_error(what), flag(f), t(time) {}
};

namespace detail {
inline std::string cvode_flag_name(int flag) {
  char* s = CVodeGetReturnFlagName(flag);
  std::string name = s ? s : "CV_UNKNOWN";
  std::free(s);
  return name;
}
inline std::string cvode_hint(int flag) {
  switch (flag) {
    case CV_TOO_MUCH_WORK: return "the response may be very stiff or chattering; try a larger tanh eps, exact stick-slip, or a looser tolerance";
    case CV_CONV_FAILURE: case CV_ERR_FAILURE: return "the step size collapsed; check the parameters for extreme values or a discontinuity, or loosen the tolerance";
    case CV_TOO_MUCH_ACC: return "the requested tolerance is below machine precision; loosen it";
    case CV_RHSFUNC_FAIL: case CV_UNREC_RHSFUNC_ERR: return "the model could not be evaluated (see the cause above)";
    default: return "check the model parameters and tolerances";
  }
}
}  // namespace detail

template <class Problem>
class Cvode {
 public:
  Cvode(Problem& problem, int n, double rtol, const double* atol, int lmm = CV_BDF) : problem_(problem), n_(n) {
#if SUNDIALS_VERSION_MAJOR >= 7
    check(SUNContext_Create(SUN_COMM_NULL, &ctx_), "SUNContext_Create", 0.0);
#else
    check(SUNContext_Create(nullptr, &ctx_), "SUNContext_Create", 0.0);
#endif
    y_ = N_VNew_Serial(n, ctx_);
    atol_ = N_VNew_Serial(n, ctx_);
    for (int i = 0; i < n; ++i) NV_Ith_S(y_, i) = 0.0, NV_Ith_S(atol_, i) = atol[i];
    A_ = SUNDenseMatrix(n, n, ctx_);
    LS_ = SUNLinSol_Dense(y_, A_, ctx_);
    mem_ = CVodeCreate(lmm, ctx_);
    if (!y_ || !atol_ || !A_ || !LS_ || !mem_) {
      release();
      throw std::runtime_error("CVODE: could not allocate the integrator");
    }
    check(CVodeSetErrHandlerFn(mem_, &Cvode::silence, this), "CVodeSetErrHandlerFn", 0.0);
    check(CVodeInit(mem_, &Cvode::rhs_trampoline, 0.0, y_), "CVodeInit", 0.0);
    check(CVodeSVtolerances(mem_, rtol, atol_), "CVodeSVtolerances", 0.0);
    check(CVodeSetUserData(mem_, this), "CVodeSetUserData", 0.0);
    check(CVodeSetLinearSolver(mem_, LS_, A_), "CVodeSetLinearSolver", 0.0);
    check(CVodeSetJacFn(mem_, &Cvode::jac_trampoline), "CVodeSetJacFn", 0.0);
    check(CVodeSetMaxNumSteps(mem_, 200000), "CVodeSetMaxNumSteps", 0.0);
  }
  Cvode(const Cvode&) = delete;
  Cvode& operator=(const Cvode&) = delete;
  ~Cvode() { release(); }

  /// Restart from (t0, y0): the multistep history is discarded (needed after any discontinuity).
  void reinit(double t0, const double* y0) {
    // CVodeReInit zeroes the counters; keep running totals.
    long nfe = 0, nst = 0;
    CVodeGetNumRhsEvals(mem_, &nfe);
    CVodeGetNumSteps(mem_, &nst);
    rhs_offset_ += nfe;
    steps_offset_ += nst;
    for (int i = 0; i < n_; ++i) NV_Ith_S(y_, i) = y0[i];
    check(CVodeReInit(mem_, t0, y_), "CVodeReInit", t0);
    t_ = t0;
  }
  /// Number of root functions and the crossing direction watched for each (0 = both).
  void set_roots(int count, const int* directions) {
    if (count == nroots_ && count == 0) return;
    check(CVodeRootInit(mem_, count, count ? &Cvode::root_trampoline : nullptr), "CVodeRootInit", t_);
    if (count) check(CVodeSetRootDirection(mem_, const_cast<int*>(directions)), "CVodeSetRootDirection", t_);
    nroots_ = count;
  }
  void set_stop_time(double t_stop) { check(CVodeSetStopTime(mem_, t_stop), "CVodeSetStopTime", t_); }
  void set_max_step(double h) { check(CVodeSetMaxStep(mem_, h), "CVodeSetMaxStep", t_); }
  void set_tolerances(double rtol, const double* atol) {
    for (int i = 0; i < n_; ++i) NV_Ith_S(atol_, i) = atol[i];
    check(CVodeSVtolerances(mem_, rtol, atol_), "CVodeSVtolerances", t_);
  }

  /// Advances towards tout; returns true if it stopped at a root. y receives the state at the returned time.
  bool advance(double tout, double& t, double* y) {
    sunrealtype tret = t_;
    const int flag = CVode(mem_, tout, y_, &tret, CV_NORMAL);
    t_ = tret;
    if (flag < 0) {
      if (pending_) std::rethrow_exception(std::exchange(pending_, nullptr));
      throw IntegrationError(flag, tret,
                             "CVODE failed with " + detail::cvode_flag_name(flag) + " at t = " +
                                 std::to_string(tret) + " s: " + detail::cvode_hint(flag) +
                                 (last_message_.empty() ? "" : " (CVODE: " + last_message_ + ")"));
    }
    for (int i = 0; i < n_; ++i) y[i] = NV_Ith_S(y_, i);
    t = tret;
    return flag == CV_ROOT_RETURN;
  }
  /// Which roots were found at the last root return (+1 / -1 direction, 0 none).
  void root_info(int* info) { check(CVodeGetRootInfo(mem_, info), "CVodeGetRootInfo", t_); }

  long rhs_evaluations() const { long n = 0; CVodeGetNumRhsEvals(mem_, &n); return n + rhs_offset_; }
  long steps() const { long n = 0; CVodeGetNumSteps(mem_, &n); return n + steps_offset_; }

 private:
  // CVODE calls C functions: a C++ exception must not cross it, so each callback
  // keeps it for advance() to rethrow and tells CVODE the call failed.
  template <class Call>
  static int guarded(void* data, Call&& call) {
    auto* self = static_cast<Cvode*>(data);
    try {
      call(self->problem_);
      return 0;
    } catch (...) {
      self->pending_ = std::current_exception();
      return -1;
    }
  }
  static int rhs_trampoline(sunrealtype t, N_Vector y, N_Vector ydot, void* data) {
    return guarded(data, [&](Problem& p) { p.rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot)); });
  }
  static int jac_trampoline(sunrealtype t, N_Vector y, N_Vector, SUNMatrix J, void* data, N_Vector, N_Vector,
                            N_Vector) {
    return guarded(data, [&](Problem& p) { p.jacobian(t, N_VGetArrayPointer(y), SUNDenseMatrix_Data(J)); });
  }
  static int root_trampoline(sunrealtype t, N_Vector y, sunrealtype* g, void* data) {
    return guarded(data, [&](Problem& p) { p.roots(t, N_VGetArrayPointer(y), g); });
  }
  static void silence(int, const char*, const char*, char* msg, void* data) {
    static_cast<Cvode*>(data)->last_message_ = msg ? msg : "";
  }
  void check(int flag, const char* call, double t) {
    if (flag < 0)
      throw IntegrationError(flag, t, std::string(call) + " failed with " + detail::cvode_flag_name(flag));
  }
  void release() {
    if (mem_) CVodeFree(&mem_);
    if (LS_) SUNLinSolFree(LS_);
    if (A_) SUNMatDestroy(A_);
    if (atol_) N_VDestroy(atol_);
    if (y_) N_VDestroy(y_);
    if (ctx_) SUNContext_Free(&ctx_);
    mem_ = nullptr; LS_ = nullptr; A_ = nullptr; atol_ = nullptr; y_ = nullptr; ctx_ = nullptr;
  }

  Problem& problem_;
  int n_;
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr, atol_ = nullptr;
  SUNMatrix A_ = nullptr;
  SUNLinearSolver LS_ = nullptr;
  void* mem_ = nullptr;
  int nroots_ = 0;
  double t_ = 0.0;
  long rhs_offset_ = 0, steps_offset_ = 0;
  std::exception_ptr pending_;
  std::string last_message_;
};

}  // namespace nlh
