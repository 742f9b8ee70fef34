//! flexloop's end-to-end tests, in one test binary (one link instead of one
//! per file): one module per area, the shared helpers in `support`.

mod support;

mod analyze_controller_cli;
mod architecture;
mod catalog_round_trip;
mod certify_cli;
mod cli;
mod cmsis_fixed;
mod compare_cli;
mod dual_sensor;
mod evaluate_cli;
mod exact_decisions;
mod export_c;
mod export_cli_contract;
mod export_embedded;
mod export_move;
mod export_octave;
mod export_python;
mod export_sampled;
mod export_spec;
mod export_two_channel;
mod hardening_cli_flags;
mod hardening_design_files;
mod hardening_fuzz;
mod hardening_inputs;
mod hardening_outputs;
mod hardening_properties;
mod hardening_result_files;
mod hardening_stress;
mod horizontal_arm;
mod move_cli;
mod move_reference;
mod paper;
mod parameter_units;
mod parametric_plants;
mod readme;
mod reference_crosscheck;
mod reliability_cli;
mod report_e2e;
mod robust_requirements;
mod serve_browser;
mod serve_page;
mod stiff_and_slow;
mod sweep_cli;
mod table_width;
