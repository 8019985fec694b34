from cosim.cli import console

console()
