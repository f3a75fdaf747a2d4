//! `relief bake`: write a material's acceleration data (max pyramid, cone map) as PNGs. The
//! work is `surface::accel::bake`; this file only parses and reports.

use std::path::PathBuf;

use relief::plan::{HeightRead, TextureRole};

/// Arguments of `relief bake`.
#[derive(Clone, Debug, clap::Args)]
pub struct BakeArgs {
    /// A material whose heights come from a texture.
    pub material: PathBuf,
    /// Folder for NAME.maxmip.png and NAME.cone.png.
    #[arg(short = 'o', long = "output", value_name = "DIR", default_value = ".")]
    pub output: PathBuf,
}

/// Bakes the material's height texture; prints each file written.
pub fn run(args: &BakeArgs) -> Result<(), String> {
    let compiled = relief::compile_file(&args.material, relief::SceneNeeds::default())
        .map_err(|e| relief::material::report(&e))?;
    let plan = &compiled.plan;
    let (Some(HeightRead::Texture { channel, depth, .. }), Some(slot)) =
        (plan.key.height, plan.key.slot_of(TextureRole::Height))
    else {
        return Err(format!(
            "{}: the material reads no height texture, so there is nothing to bake",
            args.material.display()
        ));
    };
    let textures = relief::render::material::load_slot_textures(&plan.textures[slot..=slot], &compiled.base_dir)
        .map_err(|e| e.to_string())?;
    let files = relief::surface::accel::bake(&textures[0], channel.index(), depth, &args.output, &plan.name)?;
    for file in files {
        println!("{}", file.display());
    }
    Ok(())
}
