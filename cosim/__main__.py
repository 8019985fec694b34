from cosim.console import console

console()
