# sim: added by the Bullet-world issue
