# Reduced-order pouring model coefficients per liquid (sim/pour/rom.hpp), fitted to
# RRS-PL pours by `sai-train calibrate` (docs/pournet.md).
liquids:
  dish_soap: {discharge: 2.90860986, yield_head_m: 0.0213608824, onset_tau_s: 0.00638626788, film_fraction: 0, fall_extra_s: 0.543630257, ref_viscosity: 0.8, ref_cohesion: 0.05, ref_adhesion: 0, rms_g: 11.6432616}
  glycerine: {discharge: 2.98741274, yield_head_m: 0.0238961475, onset_tau_s: 0.00629730878, film_fraction: 0, fall_extra_s: 0.702882056, ref_viscosity: 50, ref_cohesion: 0.001, ref_adhesion: 0.005, rms_g: 16.1348443}
  hand_gel: {discharge: 0.657465071, yield_head_m: 0.0049833144, onset_tau_s: 0.0223263095, film_fraction: 0, fall_extra_s: 0.338941204, ref_viscosity: 0.5, ref_cohesion: 0.04, ref_adhesion: 0, rms_g: 13.061755}
  honey: {discharge: 2.70186125, yield_head_m: 0.0216508635, onset_tau_s: 0.00791401104, film_fraction: 0.184815031, fall_extra_s: 0.990871961, ref_viscosity: 65, ref_cohesion: 0.001, ref_adhesion: 0.025, rms_g: 18.8187653}
  ink: {discharge: 0.358971488, yield_head_m: 0.0028963646, onset_tau_s: 0.257579521, film_fraction: 0.0466418707, fall_extra_s: 0.091174572, ref_viscosity: 0.05, ref_cohesion: 0.0025, ref_adhesion: 0.0001, rms_g: 14.7467264}
  ketchup: {discharge: 2.76397101, yield_head_m: 0.0183904826, onset_tau_s: 0.00501150228, film_fraction: 0.412652323, fall_extra_s: 0.999597247, ref_viscosity: 80, ref_cohesion: 0.001, ref_adhesion: 0.1, rms_g: 11.9909459}
  milk: {discharge: 0.348816412, yield_head_m: 0.00499777985, onset_tau_s: 0.00528299822, film_fraction: 0.00229424882, fall_extra_s: 0.150844066, ref_viscosity: 0.5, ref_cohesion: 0.03, ref_adhesion: 0, rms_g: 17.0889609}
  oil: {discharge: 0.372970618, yield_head_m: 0.00345217136, onset_tau_s: 0.27360203, film_fraction: 0.0526491845, fall_extra_s: 0.118893046, ref_viscosity: 6.5, ref_cohesion: 0.001, ref_adhesion: 0.001, rms_g: 21.6405942}
  water: {discharge: 0.375665435, yield_head_m: 0.00326995966, onset_tau_s: 0.22849724, film_fraction: 0.0488149262, fall_extra_s: 0.0930753845, ref_viscosity: 0.01, ref_cohesion: 0.001, ref_adhesion: 0.0001, rms_g: 13.6829606}
