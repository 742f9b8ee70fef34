//! (a) The design-file parser: arbitrary text through `toml::from_str::<DesignFile>`,
//! then, for files that parse, the validation every command runs before
//! computing (requirements, model-set expansion, plant transfer functions).
//! Must return Ok or Err, never panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(file) = toml::from_str::<design::DesignFile>(text) else { return };
    let _ = file.requirements.validate();
    if let Ok(models) = file.models.expand(&file.plant) {
        for m in models.iter().take(8) {
            let _ = m.tf.poles();
        }
    }
    let _ = file.plant.transfer_function();
});
