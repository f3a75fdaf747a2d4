//! The graph's rules: names resolve, no cycles, types fit, caps hold; unused nodes are warnings.
//! Every problem is a `MaterialError` pointing at the node's text (`graph."name".field`).

use std::collections::BTreeMap;

use super::{Node, Outputs, ParamDefault, Ty};
use crate::material::{
    Channel, ErrorKind, HeightSource, MAX_GRAPH_DEPTH, MAX_GRAPH_NODES, Material, MaterialError, locate,
};

struct Checker<'a> {
    source: &'a str,
    errors: Vec<MaterialError>,
}

impl Checker<'_> {
    fn error(&mut self, kind: ErrorKind, path: &[&str], message: String, help: String) {
        self.errors.push(MaterialError {
            kind,
            field: path.join("."),
            message,
            help: Some(help),
            span: locate(self.source, path),
        });
    }
}

/// The inputs of a node: (field, node name, the types it accepts).
fn inputs(node: &Node) -> Vec<(&'static str, &str, &'static [Ty])> {
    const VALUE: &[Ty] = &[Ty::Scalar, Ty::Color];
    const SCALAR: &[Ty] = &[Ty::Scalar];
    const NORMAL: &[Ty] = &[Ty::Normal];
    const UV: &[Ty] = &[Ty::Uv];
    match node {
        Node::Uv { .. } | Node::Scalar(_) | Node::Color(_) | Node::Param { .. } => vec![],
        Node::Texture { uv, .. } | Node::NormalMap { uv, .. } => uv.iter().map(|uv| ("uv", uv.as_str(), UV)).collect(),
        Node::Add { a, b } | Node::Multiply { a, b } | Node::Max { a, b } => vec![("a", a, VALUE), ("b", b, VALUE)],
        Node::Mix { a, b, mask } => vec![("a", a, VALUE), ("b", b, VALUE), ("mask", mask, SCALAR)],
        Node::Clamp { input, .. } | Node::OneMinus { input } | Node::Remap { input, .. } => {
            vec![("input", input, VALUE)]
        }
        Node::HeightBlend { a, b, mask, .. } => vec![("a", a, SCALAR), ("b", b, SCALAR), ("mask", mask, SCALAR)],
        Node::BlendNormals { base, detail, .. } => vec![("base", base, NORMAL), ("detail", detail, NORMAL)],
    }
}

/// A node's type from its inputs' types (which the checker has already found acceptable).
fn node_type(node: &Node, input: impl Fn(&str) -> Ty) -> Ty {
    match node {
        Node::Uv { .. } => Ty::Uv,
        Node::Texture { channel: Some(_), .. } | Node::Scalar(_) | Node::HeightBlend { .. } => Ty::Scalar,
        Node::Texture { channel: None, .. } | Node::Color(_) => Ty::Color,
        Node::Param { value, .. } => match value {
            ParamDefault::Scalar(_) => Ty::Scalar,
            ParamDefault::Color(_) => Ty::Color,
        },
        Node::NormalMap { .. } | Node::BlendNormals { .. } => Ty::Normal,
        Node::Add { a, b } | Node::Multiply { a, b } | Node::Max { a, b } | Node::Mix { a, b, .. } => {
            if input(a) == Ty::Color || input(b) == Ty::Color {
                Ty::Color
            } else {
                Ty::Scalar
            }
        }
        Node::Clamp { input: i, .. } | Node::OneMinus { input: i } | Node::Remap { input: i, .. } => input(i),
    }
}

fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Checks `m.graph` and the slots that name its nodes (`source` is the file's text, for
/// spans; `channels` the declared textures' channel counts). Returns the errors and the
/// warnings (nodes that no slot reads).
pub fn check(m: &Material, source: &str, channels: &BTreeMap<String, u8>) -> (Vec<MaterialError>, Vec<MaterialError>) {
    let mut c = Checker {
        source,
        errors: Vec::new(),
    };
    let graph = &m.graph;
    if graph.is_empty() {
        return (c.errors, Vec::new());
    }
    if graph.len() > MAX_GRAPH_NODES {
        c.error(
            ErrorKind::TooLarge,
            &["graph"],
            format!(
                "the graph has {} nodes, more than the cap of {MAX_GRAPH_NODES}",
                graph.len()
            ),
            "share nodes (a node may feed several others) or bake part of the graph into a texture".into(),
        );
        return (c.errors, Vec::new());
    }
    let q = |name: &str| format!("\"{name}\"");
    let names: Vec<&str> = graph.keys().map(String::as_str).collect();

    // Names, references and texture reads.
    for (name, node) in graph {
        let qn = q(name);
        if !is_identifier(name) {
            c.error(
                ErrorKind::OutOfRange,
                &["graph", &qn],
                format!("node name \"{name}\" is not an identifier"),
                "use letters, digits and `_`, starting with a letter".into(),
            );
        }
        if m.textures.contains_key(name) {
            c.error(
                ErrorKind::Conflict,
                &["graph", &qn],
                format!("\"{name}\" is both a texture and a graph node, so a slot naming it is ambiguous"),
                "rename the node".into(),
            );
        }
        for (field, input, _) in inputs(node) {
            if !graph.contains_key(input) {
                c.error(
                    ErrorKind::UnknownNode,
                    &["graph", &qn, field],
                    format!("`{field}` of node \"{name}\" names \"{input}\", which is not a node of `graph`"),
                    format!("name one of the nodes: {}", names.join(", ")),
                );
            }
        }
        let (texture, channel, normal) = match node {
            Node::Texture { texture, channel, .. } => (texture, *channel, false),
            Node::NormalMap { texture, .. } => (texture, None, true),
            _ => continue,
        };
        match channels.get(texture) {
            None if !m.textures.contains_key(texture) => {
                let known: Vec<&str> = m.textures.keys().map(String::as_str).collect();
                c.error(
                    ErrorKind::UnknownTexture,
                    &["graph", &qn, "texture"],
                    format!("node \"{name}\" reads texture \"{texture}\", which is not declared in `textures`"),
                    format!("use one of: {}", known.join(", ")),
                );
            }
            None => {}
            Some(&count) => {
                let missing = match channel {
                    Some(ch) => !crate::material::has_channel(count, ch),
                    None => count < 3,
                };
                if missing {
                    let wanted = match (channel, normal) {
                        (Some(ch), _) => format!("channel {ch:?}"),
                        (None, true) => "R, G and B (a normal map)".into(),
                        (None, false) => "R, G and B (a colour read; give `channel` for one channel)".into(),
                    };
                    c.error(
                        ErrorKind::MissingChannel,
                        &["graph", &qn, "texture"],
                        format!(
                            "node \"{name}\" reads {wanted} of texture \"{texture}\", which has {count} channel(s)"
                        ),
                        "choose a channel the image has (a grey image has R; grey + alpha R and A)".into(),
                    );
                }
            }
        }
    }
    if !c.errors.is_empty() {
        return (c.errors, Vec::new());
    }

    // Cycles: a depth-first walk; reaching a node still on the path closes a cycle.
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        OnPath,
        Done,
    }
    let mut mark: BTreeMap<&str, Mark> = names.iter().map(|n| (*n, Mark::New)).collect();
    let mut order: Vec<&str> = Vec::new();
    fn visit<'g>(
        name: &'g str,
        graph: &'g BTreeMap<String, Node>,
        mark: &mut BTreeMap<&'g str, Mark>,
        path: &mut Vec<&'g str>,
        order: &mut Vec<&'g str>,
    ) -> Option<Vec<&'g str>> {
        match mark[name] {
            Mark::Done => return None,
            Mark::OnPath => {
                let start = path.iter().position(|n| *n == name).unwrap_or(0);
                let mut cycle = path[start..].to_vec();
                cycle.push(name);
                return Some(cycle);
            }
            Mark::New => {}
        }
        mark.insert(name, Mark::OnPath);
        path.push(name);
        for (_, input, _) in inputs(&graph[name]) {
            let (input, _) = graph.get_key_value(input).expect("references were checked");
            if let Some(cycle) = visit(input, graph, mark, path, order) {
                return Some(cycle);
            }
        }
        path.pop();
        mark.insert(name, Mark::Done);
        order.push(name);
        None
    }
    for name in &names {
        if let Some(cycle) = visit(name, graph, &mut mark, &mut Vec::new(), &mut order) {
            let at = cycle[cycle.len() - 2];
            c.error(
                ErrorKind::Cycle,
                &["graph", &q(at)],
                format!("the graph has a cycle: {}", cycle.join(" -> ")),
                "a graph is evaluated inputs first, so no node may depend on itself: break the cycle".into(),
            );
            return (c.errors, Vec::new());
        }
    }

    // Depth (nodes on the longest input chain) and types, inputs first.
    let mut depth: BTreeMap<&str, usize> = BTreeMap::new();
    let mut types: BTreeMap<&str, Ty> = BTreeMap::new();
    for name in &order {
        let node = &graph[*name];
        let qn = q(name);
        let ins = inputs(node);
        let d = 1 + ins.iter().map(|(_, i, _)| depth[i]).max().unwrap_or(0);
        depth.insert(name, d);
        if d == MAX_GRAPH_DEPTH + 1 {
            c.error(
                ErrorKind::TooLarge,
                &["graph", &qn],
                format!("node \"{name}\" is {d} nodes deep, more than the cap of {MAX_GRAPH_DEPTH}"),
                "flatten the chain (e.g. one Mix instead of nested ones)".into(),
            );
        }
        let mut ok = true;
        for (field, input, accepted) in &ins {
            let ty = types[input];
            if !accepted.contains(&ty) {
                ok = false;
                let want: Vec<&str> = accepted.iter().map(|t| t.describe()).collect();
                c.error(
                    ErrorKind::Type,
                    &["graph", &qn, field],
                    format!(
                        "`{field}` of node \"{name}\" is {} (node \"{input}\"); {} expected",
                        ty.describe(),
                        want.join(" or ")
                    ),
                    match (ty, accepted.first()) {
                        (Ty::Color, Some(Ty::Scalar)) => {
                            "read one channel: `Texture(texture: ..., channel: R)`".to_string()
                        }
                        _ => format!("connect {} here", want.join(" or ")),
                    },
                );
            }
        }
        let ty = if ok {
            node_type(node, |i| types[i])
        } else {
            // Keep checking the rest with the type the node would have had.
            node_type(node, |_| Ty::Scalar)
        };
        types.insert(name, ty);
        // Runtime values that would make the maths undefined.
        let mut range = |field: &str, ok: bool, message: String, help: &str| {
            if !ok {
                c.error(ErrorKind::OutOfRange, &["graph", &qn, field], message, help.into());
            }
        };
        match node {
            Node::Remap { from, to, .. } => {
                let finite = from.iter().chain(to).all(|v| v.is_finite());
                range(
                    "from",
                    finite && from[0] != from[1],
                    format!("`from` of node \"{name}\" is {from:?}; its ends must differ"),
                    "give the input's range, e.g. from: (0.0, 1.0)",
                );
            }
            Node::Clamp { min, max, .. } => range(
                "min",
                min.is_finite() && max.is_finite() && min <= max,
                format!("node \"{name}\" clamps to [{min}, {max}]"),
                "use min <= max",
            ),
            Node::HeightBlend { depth, .. } => range(
                "depth",
                *depth > 0.0 && *depth <= 1.0,
                format!("`depth` of node \"{name}\" is {depth}, outside (0, 1]"),
                "a transition width in height units, e.g. 0.2",
            ),
            Node::Uv {
                scale,
                offset,
                rotation,
            } => range(
                "scale",
                scale
                    .iter()
                    .chain(offset)
                    .chain([rotation])
                    .all(|v| v.is_finite() && v.abs() <= 1.0e4),
                format!("node \"{name}\" has a non-finite or huge transform"),
                "use finite values up to 1e4",
            ),
            Node::Scalar(v) => range(
                "",
                v.is_finite(),
                format!("node \"{name}\" is {v}"),
                "use a finite number",
            ),
            Node::Color(v)
            | Node::Param {
                value: ParamDefault::Color(v),
                ..
            } => range(
                "",
                v.iter().all(|v| v.is_finite()),
                format!("node \"{name}\" is {v:?}"),
                "use finite numbers",
            ),
            Node::Param {
                name: param,
                value: ParamDefault::Scalar(v),
            } => range(
                "name",
                v.is_finite() && is_identifier(param),
                format!("parameter \"{param}\" of node \"{name}\" has value {v}"),
                "an identifier for a name and a finite default",
            ),
            _ => {}
        }
    }

    // The slots that name nodes: their types, and what a slot's own fields cannot say of one.
    let slots = Outputs::of(m);
    let mut slot_type = |field: &str, node: &str, want: &[Ty], help: &str| {
        let ty = types[node];
        if !want.contains(&ty) {
            let names: Vec<&str> = want.iter().map(|t| t.describe()).collect();
            c.error(
                ErrorKind::Type,
                &field.split('.').collect::<Vec<_>>(),
                format!(
                    "`{field}` names node \"{node}\", {}; {} expected",
                    ty.describe(),
                    names.join(" or ")
                ),
                help.into(),
            );
        }
    };
    if let Some(node) = slots.albedo {
        slot_type("albedo", node, &[Ty::Color, Ty::Scalar], "name a colour node");
    }
    if let Some(node) = slots.height {
        slot_type(
            "height.source.texture",
            node,
            &[Ty::Scalar],
            "name a scalar node, e.g. a Texture node with a channel",
        );
    }
    if let Some(node) = slots.normal {
        slot_type(
            "normal_map.texture",
            node,
            &[Ty::Normal],
            "name a NormalMap or BlendNormals node",
        );
    }
    if let Some(node) = slots.metallic_roughness {
        slot_type(
            "lighting.metallic_roughness",
            node,
            &[Ty::Color],
            "name a colour node packed as glTF packs it (G roughness, B metallic), e.g. the \
             roughness times a Color(0.0, 1.0, 0.0) node, plus a Color(0.0, 0.0, 1.0) node",
        );
    }
    if let Some(node) = slots.occlusion {
        slot_type(
            "lighting.occlusion.texture",
            node,
            &[Ty::Scalar, Ty::Color],
            "name a scalar node (or a colour node, whose R is read as glTF reads it)",
        );
    }
    if let Some(node) = slots.emissive {
        slot_type(
            "lighting.emissive_texture",
            node,
            &[Ty::Color, Ty::Scalar],
            "name a colour node",
        );
    }
    if let (Some(_), Some(h)) = (slots.height, &m.height) {
        if let HeightSource::Texture(tc) = &h.source
            && tc.channel != Channel::R
        {
            c.error(
                ErrorKind::Conflict,
                &["height", "source", "channel"],
                "a graph node has no channels; its Texture nodes choose them".into(),
                "remove `channel` and give it in the node's Texture reads".into(),
            );
        }
        if h.kind == crate::material::HeightMapKind::Depth {
            c.error(
                ErrorKind::Conflict,
                &["height", "kind"],
                "`kind: Depth` converts one map; a graph height is a height already".into(),
                "remove `kind` and use a OneMinus node".into(),
            );
        }
        if m.mode.derives() {
            c.error(
                ErrorKind::Conflict,
                &["height", "source", "texture"],
                format!(
                    "mode {:?} builds acceleration data from one height texture; a graph height is computed",
                    m.mode
                ),
                "use mode Relief, Occlusion or Steep with a graph height".into(),
            );
        }
        let node = slots.height.expect("matched");
        let mut reads_texture = false;
        let mut stack = vec![node];
        while let Some(n) = stack.pop() {
            reads_texture |= matches!(graph[n], Node::Texture { .. } | Node::NormalMap { .. });
            stack.extend(inputs(&graph[n]).into_iter().map(|(_, i, _)| i));
        }
        if !reads_texture {
            c.error(
                ErrorKind::Conflict,
                &["height", "source", "texture"],
                format!("the height graph of \"{node}\" reads no texture, so it has no texel size or slope"),
                "use `source: Constant(value)` for a flat field".into(),
            );
        }
    }
    if let (Some(_), Some(map)) = (slots.normal, &m.normal_map)
        && (map.space != crate::material::NormalSpace::Tangent
            || map.format != crate::material::NormalFormat::Rgb
            || map.green != crate::material::GreenAxis::Up)
    {
        c.error(
            ErrorKind::Conflict,
            &["normal_map", "texture"],
            "a graph normal is in tangent space and decoded by its NormalMap nodes".into(),
            "remove `space`, `format` and `green` here and give them in the NormalMap nodes".into(),
        );
    }

    // Warnings: nodes that no slot reads.
    let mut used: Vec<&str> = Vec::new();
    let mut stack: Vec<&str> = slots.all().into_iter().flatten().collect();
    while let Some(n) = stack.pop() {
        if !used.contains(&n) {
            used.push(n);
            stack.extend(inputs(&graph[n]).into_iter().map(|(_, i, _)| i));
        }
    }
    let mut warnings: Vec<MaterialError> = names
        .iter()
        .filter(|n| !used.contains(n))
        .map(|n| {
            let qn = q(n);
            MaterialError {
                kind: ErrorKind::UnusedInput,
                field: format!("graph.{qn}"),
                message: format!("node \"{n}\" is not read by any slot"),
                help: Some(
                    "remove it, or connect it to a slot (albedo, height, normal_map or a lighting texture)".into(),
                ),
                span: locate(source, &["graph", &qn]),
            }
        })
        .collect();
    // A height graph whose values can leave [0, 1]: every march searches heights from 1 down
    // to 0, so a layer sum that reaches past 1 is cut flat there whatever the sample count (the
    // bounds assume each texel in [0, 1], as normalised images are; see `eval::bounds`).
    if let Some(node) = slots.height
        && c.errors.is_empty()
    {
        let outputs = Outputs {
            height: Some(node),
            ..Default::default()
        };
        let built = super::build(graph, outputs);
        let unit = |_| (glam::Vec4::ZERO, glam::Vec4::ONE);
        let (lo, hi) = super::eval::bounds(&built.key, super::Output::Height, &built.values, &unit);
        if lo.x < -1e-6 || hi.x > 1.0 + 1e-6 {
            warnings.push(MaterialError {
                kind: ErrorKind::OutOfRange,
                field: "height.source.texture".into(),
                message: format!(
                    "the height graph of \"{node}\" can reach {:.3} to {:.3}, but marches search heights in [0, 1]: what lies outside is cut flat",
                    lo.x, hi.x
                ),
                help: Some("scale the layers so the combined height stays in [0, 1] (e.g. weights that sum to 1), and use `height.scale` for depth".into()),
                span: locate(source, &["height", "source", "texture"]),
            });
        }
    }
    (c.errors, warnings)
}

/// The textures a graph's nodes read (so validation counts them as used).
pub(crate) fn textures(m: &Material) -> impl Iterator<Item = &str> {
    m.graph.values().filter_map(|n| match n {
        Node::Texture { texture, .. } | Node::NormalMap { texture, .. } => Some(texture.as_str()),
        _ => None,
    })
}
