//! The commands that print what inhand is made of: frame layouts, the contract, a scene, the iceoryx2 configuration, the default configuration.

use inhand_launcher::bad_input::BadInput;
use inhand_runtime::EpisodeArgs;
use inhand_runtime::layout::protocol_layout;

pub fn print_scene(args: &EpisodeArgs, run_id: Option<&str>) -> anyhow::Result<()> {
    #[derive(serde::Serialize)]
    struct SceneJson {
        run_tag: u64,
        #[serde(flatten)]
        scenario: inhand_model::scenario::Scenario,
    }
    let episode = args.resolve().map_err(BadInput::cause)?;
    if let Some(id) = run_id {
        inhand_runtime::run::validate_run_id(id).map_err(BadInput::cause)?;
    }
    let scenario = inhand_model::scenario::Scenario::for_episode(&episode)?;
    let run_tag = run_id.map_or(0, inhand_runtime::run::run_tag);
    println!("{}", serde_json::to_string(&SceneJson { run_tag, scenario })?);
    Ok(())
}

pub fn print_layout(json: bool) -> anyhow::Result<()> {
    let layout = protocol_layout();
    if json {
        println!("{}", serde_json::to_string(&layout)?);
        return Ok(());
    }
    println!("frame version {}, iceoryx2 {}", layout.frame_version, layout.iceoryx2_version);
    for ty in &layout.types {
        println!("\n{} ({}): {} bytes, align {}", ty.name, ty.type_name, ty.size, ty.align);
        for f in &ty.fields {
            println!("  {:>4}  {:<32} {:<24} {:>4} bytes", f.offset, f.name, f.type_name, f.size);
        }
    }
    Ok(())
}
