use ctbt::expr::*;
struct R(Vec<(String, VarId)>);
impl Resolve for R {
    fn resolve(&self, n: &str) -> Resolved {
        self.0
            .iter()
            .find(|(m, _)| m == n)
            .map_or(Resolved::Unknown, |(_, v)| Resolved::Var(*v))
    }
    fn candidates(&self) -> Vec<String> {
        self.0.iter().map(|(n, _)| n.clone()).collect()
    }
}
fn run(src: String, stack: usize) -> bool {
    std::thread::Builder::new()
        .stack_size(stack)
        .spawn(move || {
            let mut p = ExprPool::new();
            let names: Vec<_> = ["x"]
                .iter()
                .map(|n| (n.to_string(), p.add_var(n, VarKind::State)))
                .collect();
            let r = R(names);
            let e = parse(&src, &mut p, &r, Type::Number);
            println!("{:?}", e.err().map(|e| e.message));
        })
        .unwrap()
        .join()
        .is_ok()
}
#[test]
fn scratch() {
    let n = 255;
    let pats = [
        format!("{}x{}", "(x or x and x < x + x * ".repeat(n), ")".repeat(n)),
        format!(
            "{}x{}",
            "(x or x and not x < x + x * -x^".repeat(n),
            ")".repeat(n)
        ),
        format!("{}x{}", "sin(".repeat(n), ")".repeat(n)),
        format!("{}x{}", "(".repeat(n), ")".repeat(n)),
        format!("{}x{}", "if(x<1, x, x + x * ".repeat(n), ")".repeat(n)),
    ];
    let i: usize = std::env::var("PAT").unwrap().parse().unwrap();
    let kb: usize = std::env::var("KB").unwrap().parse().unwrap();
    run(pats[i].clone(), kb * 1024);
}
