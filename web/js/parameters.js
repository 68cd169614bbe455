// The 18 parameters of the gait family (the paper's §3.3, in its order), as the result document
// names them: symbol, meaning and unit. Slopes dδ/dα are ratios of angles (rad/rad).
export const PARAMETERS = [
  ['T_ds', 'T_{ds}', 'duration of double support', 's'],
  ['alpha_ids', 'α_{ids}', 'α at the start of double support', 'rad'],
  ['delta1_ids', 'δ_1 ids', 'front knee δ1 at the start of double support', 'rad'],
  ['theta_ids', 'θ_{ids}', 'torso angle at the start of double support', 'rad'],
  ['alpha_fds', 'α_{fds}', 'α at the end of double support', 'rad'],
  ['delta1_fds', 'δ_1 fds', 'front knee δ1 at the end of double support', 'rad'],
  ['theta_fds', 'θ_{fds}', 'torso angle at the end of double support', 'rad'],
  ['d', 'd', 'step length', 'm'],
  ['alpha_dot_iss', 'α̇_{iss}', 'α̇ at the start of single support', 'rad/s'],
  ['delta1_slope_iss', 'dδ_1/dα iss', 'stance-knee slope at the start of single support', 'rad/rad'],
  ['delta2_slope_iss', 'dδ_2/dα iss', 'stance-hip slope at the start of single support', 'rad/rad'],
  ['alpha_dot_fss', 'α̇_{fss}', 'α̇ at the end of single support', 'rad/s'],
  ['delta1_slope_fss', 'dδ_1/dα fss', 'stance-knee slope at the end of single support', 'rad/rad'],
  ['delta2_slope_fss', 'dδ_2/dα fss', 'stance-hip slope at the end of single support', 'rad/rad'],
  ['delta1_int', 'δ_1 int', 'stance knee at mid single support', 'rad'],
  ['theta_int', 'θ_{int}', 'torso angle at mid single support', 'rad'],
  ['x_p_int', 'x_{p,int}', 'swing foot ahead of the stance foot at mid single support', 'm'],
  ['y_p_int', 'y_{p,int}', 'swing-foot height at mid single support', 'm'],
];
