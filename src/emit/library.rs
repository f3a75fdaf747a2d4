//! The surface-function library: a module with no entry points and no global bindings, whose
//! functions take what they read as parameters.
//!
//! `compose::compose_library` writes the library from the same templates as the modules, so its
//! functions read globals (`t_height`, `s_material`, `material.height_scale`, `uv_ddx`).
//! [`build_library`] lifts every global a function reads, itself or through its callees, into
//! a leading parameter and passes it on at each call: a texture or a sampler as itself, the
//! material uniform as one value per field read, a private as its value. Nothing here knows a
//! technique: the transform is the same for every template.

use std::collections::BTreeSet;

use naga::{AddressSpace, Block, Expression, Function, FunctionArgument, Handle, Span, Statement, TypeInner};

use super::{EmitError, validate};

/// One global value a function reads, in parameter order: textures, samplers, uniform fields,
/// privates (each by declaration order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Capture {
    /// A texture (`sampler: false`) or sampler global, passed as itself.
    Resource { sampler: bool, global: usize },
    /// Field `index` of a uniform struct global, passed by value.
    Field { global: usize, index: u32 },
    /// A private global that is only read, passed by value.
    Private { global: usize },
}

/// Parses, validates and lifts the library's globals into parameters; then drops the globals
/// and every type only they used, and validates again.
pub fn build_library(wgsl: &str, key: &str) -> Result<(naga::Module, naga::valid::ModuleInfo), EmitError> {
    let fail = |stage, message| EmitError {
        key: key.to_string(),
        stage,
        message,
    };
    let mut module =
        naga::front::wgsl::parse_str(wgsl).map_err(|e| fail("library WGSL parsing", e.emit_to_string(wgsl)))?;
    validate(&module).map_err(|e| fail("library validation", e.emit_to_string(wgsl)))?;
    if !module.entry_points.is_empty() {
        return Err(fail("library lifting", "a library has no entry points".into()));
    }
    lift_globals(&mut module).map_err(|m| fail("library lifting", m))?;
    validate(&module).map_err(|e| fail("library validation after lifting", e.emit_to_string(wgsl)))?;
    drop_globals(&mut module);
    let info = validate(&module).map_err(|e| fail("library validation after compaction", e.emit_to_string(wgsl)))?;
    Ok((module, info))
}

/// Rewrites every function to read its globals through leading parameters.
fn lift_globals(module: &mut naga::Module) -> Result<(), String> {
    let globals: Vec<_> = module.global_variables.iter().map(|(h, g)| (h, g.clone())).collect();
    let global_index = |h: Handle<naga::GlobalVariable>| globals.iter().position(|(g, _)| *g == h).unwrap_or(0);
    // Functions only call earlier ones (naga orders them so), so a callee's captures are known
    // before its callers are rewritten.
    let mut captures_of: Vec<Vec<Capture>> = Vec::new();
    let handles: Vec<Handle<Function>> = module.functions.iter().map(|(h, _)| h).collect();
    for &handle in &handles {
        let function = &module.functions[handle];
        // Expressions read as a capture: a resource global itself, the load of a uniform's
        // field, the load of a private.
        let mut replaced: Vec<(Handle<Expression>, Capture)> = Vec::new();
        for (h, expression) in function.expressions.iter() {
            let capture = match *expression {
                Expression::GlobalVariable(g) => {
                    let (_, global) = &globals[global_index(g)];
                    match global.space {
                        AddressSpace::Handle => Some(Capture::Resource {
                            sampler: matches!(module.types[global.ty].inner, TypeInner::Sampler { .. }),
                            global: global_index(g),
                        }),
                        _ => None,
                    }
                }
                Expression::Load { pointer } => match function.expressions[pointer] {
                    Expression::GlobalVariable(g) if globals[global_index(g)].1.space == AddressSpace::Private => {
                        Some(Capture::Private {
                            global: global_index(g),
                        })
                    }
                    Expression::AccessIndex { base, index } => match function.expressions[base] {
                        Expression::GlobalVariable(g) if globals[global_index(g)].1.space == AddressSpace::Uniform => {
                            Some(Capture::Field {
                                global: global_index(g),
                                index,
                            })
                        }
                        _ => None,
                    },
                    _ => None,
                },
                _ => None,
            };
            if let Some(capture) = capture {
                replaced.push((h, capture));
            }
        }
        let mut captures: BTreeSet<Capture> = replaced.iter().map(|&(_, c)| c).collect();
        for callee in calls(&function.body) {
            let index = handles.iter().position(|&h| h == callee).unwrap_or(0);
            captures.extend(captures_of.get(index).into_iter().flatten().copied());
        }
        let captures: Vec<Capture> = captures.into_iter().collect();
        let mut parameters = Vec::new();
        for &capture in &captures {
            parameters.push(parameter(module, &globals, capture)?);
        }

        let function = &mut module.functions[handle];
        let lifted = captures.len() as u32;
        let position = |c: Capture| captures.iter().position(|&x| x == c).unwrap_or(0) as u32;
        for (_, expression) in function.expressions.iter_mut() {
            if let Expression::FunctionArgument(i) = expression {
                *i += lifted;
            }
        }
        for (h, capture) in replaced {
            function.expressions[h] = Expression::FunctionArgument(position(capture));
        }
        let arguments: Vec<Handle<Expression>> = (0..lifted)
            .map(|i| {
                function
                    .expressions
                    .append(Expression::FunctionArgument(i), Span::UNDEFINED)
            })
            .collect();
        parameters.append(&mut function.arguments);
        function.arguments = parameters;
        let callee_captures = |callee: Handle<Function>| -> Vec<Handle<Expression>> {
            let index = handles.iter().position(|&h| h == callee).unwrap_or(0);
            captures_of[index]
                .iter()
                .map(|&c| arguments[position(c) as usize])
                .collect()
        };
        rewrite_block(&mut function.body, &function.expressions, &callee_captures);
        captures_of.push(captures);
    }
    Ok(())
}

/// The parameter a capture becomes: the global's (or the field's) name and type.
fn parameter(
    module: &naga::Module,
    globals: &[(Handle<naga::GlobalVariable>, naga::GlobalVariable)],
    capture: Capture,
) -> Result<FunctionArgument, String> {
    let (name, ty) = match capture {
        Capture::Resource { global, .. } | Capture::Private { global } => {
            let g = &globals[global].1;
            (g.name.clone(), g.ty)
        }
        Capture::Field { global, index } => {
            let g = &globals[global].1;
            let TypeInner::Struct { ref members, .. } = module.types[g.ty].inner else {
                return Err(format!("uniform {:?} is not a struct", g.name));
            };
            let member = &members[index as usize];
            (member.name.clone(), member.ty)
        }
    };
    Ok(FunctionArgument {
        name,
        ty,
        binding: None,
    })
}

/// The functions a block calls, nested blocks included.
fn calls(block: &Block) -> Vec<Handle<Function>> {
    let mut out = Vec::new();
    visit_blocks(block, &mut |b| {
        for statement in b.iter() {
            if let Statement::Call { function, .. } = *statement {
                out.push(function);
            }
        }
    });
    out
}

fn visit_blocks(block: &Block, f: &mut dyn FnMut(&Block)) {
    f(block);
    for statement in block.iter() {
        match statement {
            Statement::Block(b) => visit_blocks(b, f),
            Statement::If { accept, reject, .. } => {
                visit_blocks(accept, f);
                visit_blocks(reject, f);
            }
            Statement::Switch { cases, .. } => cases.iter().for_each(|c| visit_blocks(&c.body, f)),
            Statement::Loop { body, continuing, .. } => {
                visit_blocks(body, f);
                visit_blocks(continuing, f);
            }
            _ => {}
        }
    }
}

/// Passes each callee's captures at its calls, and splits `Emit` ranges around the
/// expressions that became parameters (which are never emitted).
fn rewrite_block(
    block: &mut Block,
    expressions: &naga::Arena<Expression>,
    callee_captures: &dyn Fn(Handle<Function>) -> Vec<Handle<Expression>>,
) {
    let old = std::mem::take(block);
    for (mut statement, span) in old.span_into_iter() {
        match &mut statement {
            Statement::Emit(range) => {
                let mut run: Option<(Handle<Expression>, Handle<Expression>)> = None;
                for h in range.clone() {
                    if expressions[h].needs_pre_emit() {
                        if let Some((first, last)) = run.take() {
                            block.push(Statement::Emit(naga::Range::new_from_bounds(first, last)), span);
                        }
                    } else {
                        run = Some((run.map_or(h, |(first, _)| first), h));
                    }
                }
                if let Some((first, last)) = run {
                    block.push(Statement::Emit(naga::Range::new_from_bounds(first, last)), span);
                }
                continue;
            }
            Statement::Call {
                function, arguments, ..
            } => {
                let mut lifted = callee_captures(*function);
                lifted.append(arguments);
                *arguments = lifted;
            }
            Statement::Block(b) => rewrite_block(b, expressions, callee_captures),
            Statement::If { accept, reject, .. } => {
                rewrite_block(accept, expressions, callee_captures);
                rewrite_block(reject, expressions, callee_captures);
            }
            Statement::Switch { cases, .. } => {
                for case in cases {
                    rewrite_block(&mut case.body, expressions, callee_captures);
                }
            }
            Statement::Loop { body, continuing, .. } => {
                rewrite_block(body, expressions, callee_captures);
                rewrite_block(continuing, expressions, callee_captures);
            }
            _ => {}
        }
        block.push(statement, span);
    }
}

/// Drops the globals, now read by no function, and every type only they used (the frame and
/// object blocks, the vertex structs, `MaterialParams`).
///
/// naga's compaction keeps what entry points reach, so a temporary fragment entry point calls
/// every function (textures and samplers from their globals, zeros for the rest) while it runs;
/// then the entry point goes, and with it the last use of the globals.
fn drop_globals(module: &mut naga::Module) {
    let mut keep = Function {
        name: Some("relief_library_keep".into()),
        ..Function::default()
    };
    let handles: Vec<_> = module.functions.iter().map(|(h, _)| h).collect();
    for handle in handles {
        let function = &module.functions[handle];
        let arguments = function
            .arguments
            .iter()
            .map(|argument| {
                let global = module
                    .global_variables
                    .iter()
                    .find(|(_, g)| g.space == AddressSpace::Handle && g.ty == argument.ty);
                let expression = match global {
                    Some((g, _)) => Expression::GlobalVariable(g),
                    None => Expression::ZeroValue(argument.ty),
                };
                keep.expressions.append(expression, Span::UNDEFINED)
            })
            .collect();
        let result = function
            .result
            .is_some()
            .then(|| keep.expressions.append(Expression::CallResult(handle), Span::UNDEFINED));
        keep.body.push(
            Statement::Call {
                function: handle,
                arguments,
                result,
            },
            Span::UNDEFINED,
        );
    }
    module.entry_points.push(naga::EntryPoint {
        name: "relief_library_keep".into(),
        stage: naga::ShaderStage::Fragment,
        early_depth_test: None,
        workgroup_size: [0; 3],
        workgroup_size_overrides: None,
        function: keep,
        mesh_info: None,
        task_payload: None,
        incoming_ray_payload: None,
    });
    naga::compact::compact(module, naga::compact::KeepUnused::No);
    module.entry_points.clear();
    module.global_variables = naga::Arena::new();
}
