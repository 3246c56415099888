# sim tests: added by the Bullet-world issue
