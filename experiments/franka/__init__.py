"""The setter on a real pair of Pandas: a robot driver on libfranka's Python bindings
(``pylibfranka``), and MuJoCo arms that answer the same calls, so that the driver's whole code
path runs in the tests (network excepted)."""
