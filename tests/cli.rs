#[test]
fn placeholder_removed_later() {}
