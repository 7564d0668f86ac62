fn main() {
    let p = std::env::args().nth(1).unwrap();
    let data = std::fs::read(p).unwrap();
    let s = gcz_codec::model::columnar::encode(&data).unwrap();
    let streams: Vec<(u8, Vec<u8>)> = s.into_iter().map(|s| (s.id, s.data)).collect();
    let mut out = Vec::new();
    let r = gcz_codec::model::columnar::decode(
        &streams,
        data.len() + 1000,
        gcz_codec::Place::Header,
        &gcz_codec::Limits::DEFAULT,
        &mut out,
    );
    println!("{r:?}");
    let a = String::from_utf8_lossy(&data);
    let b = String::from_utf8_lossy(&out);
    for (x, y) in a.lines().zip(b.lines()) {
        if x != y {
            println!("- {x}\n+ {y}");
        }
    }
}
