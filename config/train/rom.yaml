# Reduced-order pouring model coefficients per liquid (sim/pour/rom.hpp), fitted to
# RRS-PL pours by `sai-train calibrate` (docs/pournet.md).
liquids:
  dish_soap: {discharge: 0.189869425, yield_head_m: 0.0138559713, onset_tau_s: 0.0457229893, film_fraction: 0.0845542703, fall_extra_s: 0.000428008454, ref_viscosity: 0.8, ref_cohesion: 0.05, ref_adhesion: 0, rms_g: 1.98044977}
  glycerine: {discharge: 0.155151783, yield_head_m: 0.0145729057, onset_tau_s: 0.005, film_fraction: 0.115132906, fall_extra_s: 0.103398514, ref_viscosity: 50, ref_cohesion: 0.001, ref_adhesion: 0.005, rms_g: 2.4887633}
  hand_gel: {discharge: 0.586685465, yield_head_m: 0.0142181809, onset_tau_s: 0.218123565, film_fraction: 0, fall_extra_s: 0, ref_viscosity: 0.5, ref_cohesion: 0.04, ref_adhesion: 0, rms_g: 2.37816975}
  honey: {discharge: 0.0738004973, yield_head_m: 0.00965069459, onset_tau_s: 0.214608268, film_fraction: 0.266828368, fall_extra_s: 0.0323299503, ref_viscosity: 65, ref_cohesion: 0.001, ref_adhesion: 0.025, rms_g: 3.17529206}
  ink: {discharge: 0.616218366, yield_head_m: 0.0125700552, onset_tau_s: 0.168164087, film_fraction: 0, fall_extra_s: 0, ref_viscosity: 0.05, ref_cohesion: 0.0025, ref_adhesion: 0.0001, rms_g: 2.62386659}
  ketchup: {discharge: 0.074484125, yield_head_m: 0.0138904774, onset_tau_s: 0.282882757, film_fraction: 0.377145929, fall_extra_s: 0.0808187933, ref_viscosity: 80, ref_cohesion: 0.001, ref_adhesion: 0.1, rms_g: 1.86123607}
  milk: {discharge: 0.443162464, yield_head_m: 0.012805728, onset_tau_s: 0.0095000655, film_fraction: 0.0447842105, fall_extra_s: 0, ref_viscosity: 0.5, ref_cohesion: 0.03, ref_adhesion: 0, rms_g: 1.96709797}
  oil: {discharge: 0.331607927, yield_head_m: 0.012894954, onset_tau_s: 0.00500507202, film_fraction: 0, fall_extra_s: 0, ref_viscosity: 6.5, ref_cohesion: 0.001, ref_adhesion: 0.001, rms_g: 3.90417481}
  water: {discharge: 0.626567789, yield_head_m: 0.0126086903, onset_tau_s: 0.147064444, film_fraction: 0, fall_extra_s: 0, ref_viscosity: 0.01, ref_cohesion: 0.001, ref_adhesion: 0.0001, rms_g: 2.36957786}
